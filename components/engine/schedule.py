"""The firing schedule the ECU follows and the MHSG controller predicts: per engine cycle
(the ECU's cycle c is the crank-angle window [720 c, 720 (c + 1)) deg from the start),
the mode and which cylinders get fuel and spark.

- mode "all" or "cda" at the start, switched all <-> cda at each of `switch_cycles`;
  in "cda" the cylinders of `cda` (a 0/1 mask) get neither fuel nor spark (deac = 1);
- skip-fire (`skip`: per cycle of the pattern a 0/1 mask of the cylinders that fire,
  repeated from cycle `skip_from`, mode "all"): a skipped cylinder gets no fuel; its
  spark still comes (deac = 0) and finds nothing to burn. The fuel of an event is
  injected in the cycle that holds its injection (before its TDC by `injection_lead`,
  300 deg for the Cylinder's default SOI of 420 deg), so a cycle's skip pattern is that
  of the events injected in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CYCLE_DEG = 720.0


@dataclass
class Schedule:
    n_cyl: int
    mode: str = "all"
    switch_cycles: tuple[float, ...] = ()
    cda: tuple[float, ...] = ()
    skip: tuple[float, ...] = ()           # flattened, n_cyl values per pattern cycle
    skip_from: int = 1
    injection_lead: float = 300.0          # deg before firing TDC
    spark_lead: float = 20.0               # deg before firing TDC (the spark's cycle)

    def mode_at(self, cycle: int) -> str:
        mode = self.mode
        for c in sorted(self.switch_cycles):
            if cycle >= c:
                mode = "cda" if mode == "all" else "all"
        return mode

    def deac(self, cycle: int) -> np.ndarray:
        """1 for each cylinder without fuel and spark in cycle `cycle`."""
        cda = np.asarray(self.cda if len(self.cda) else np.zeros(self.n_cyl), dtype=float)
        return cda.copy() if self.mode_at(cycle) == "cda" else np.zeros(self.n_cyl)

    def fuelled(self, cycle: int) -> np.ndarray:
        """True for each cylinder that gets fuel in cycle `cycle`."""
        on = self.deac(cycle) < 0.5
        if len(self.skip) and cycle >= self.skip_from:
            pat = np.asarray(self.skip, dtype=float).reshape(-1, self.n_cyl)
            on = on & (pat[(cycle - self.skip_from) % len(pat)] > 0.5)
        return on

    def fires(self, cyl: int, tdc_abs_deg: float) -> bool:
        """Whether the event of cylinder `cyl` (from 0) at the absolute firing TDC angle
        `tdc_abs_deg` (from the start of the run) burns: fuel injected in its injection
        cycle and a spark in its spark cycle."""
        c_inj = math.floor((tdc_abs_deg - self.injection_lead) / CYCLE_DEG)
        c_sp = math.floor((tdc_abs_deg - self.spark_lead) / CYCLE_DEG)
        if c_inj < 0:
            return bool(self.deac(0)[cyl] < 0.5)
        return bool(self.fuelled(c_inj)[cyl] and self.deac(c_sp)[cyl] < 0.5)

    @property
    def changes(self) -> bool:
        """Whether the pattern changes in the run (a switch or skip-fire)."""
        return bool(len(self.switch_cycles) or len(self.skip))
