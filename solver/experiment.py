"""How to run a model: the experiment settings, and the selection of output signals."""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field


@dataclass
class Experiment:
    """How to run a model. Times in s, angles in rad (SI), as everywhere inside.

    quad_error_control: whether the integrator's error test includes the accounting
    integrals (work, heat, mass meters: CVODES quadratures). Off by default: they are
    integrated with the same steps and formula as the states (their closure against
    the states is exact to the Newton tolerance, tests/test_conservation.py) but do not
    shorten the steps."""

    start_time: float = 0.0
    stop_time: float | None = 1.0
    output_interval: float | None = None
    rtol: float = 1e-6
    atol: float = 1e-8
    solver: str = "auto"         # auto | cvodes | idas | cvode_c (solver/cvode_c.py)
    compiled: bool = False
    domain: str = "time"         # time | crank
    crank: str | None = None     # the crank angle variable, e.g. "crank.phi"
    stop_angle: float | None = None
    output_angle: float | None = None
    max_num_steps: int = 200000
    outputs: list[str] = field(default_factory=lambda: ["*"])
    #: of the outputs, those computed for the run's own report only (Result.internal)
    internal_outputs: list[str] = field(default_factory=list)
    progress: bool = True
    quad_error_control: bool = False

    def validate(self) -> None:
        if self.domain not in ("time", "crank"):
            raise ValueError(f"experiment.domain must be time or crank, not {self.domain}")
        if self.domain == "crank":
            if not self.crank:
                raise ValueError("experiment.crank must name the crank angle variable "
                                 "(e.g. crank.phi) in the crank domain")
            if self.stop_angle is None:
                raise ValueError("give experiment.cycles or experiment.stop_angle in the "
                                 "crank domain")
        elif self.stop_time is None or self.stop_time <= self.start_time:
            raise ValueError("experiment.stop_time must be after start_time")


def select_outputs(names: list[str], patterns: list[str]) -> list[str]:
    """The names that match the patterns (shell wildcards), in pattern order."""
    sel: list[str] = []
    known = set(names)
    seen: set[str] = set()
    for pat in patterns:
        # an exact name first: "v[1]" is an array element, not a character class
        hits = [pat] if pat in known else [n for n in names if fnmatch.fnmatchcase(n, pat)]
        for h in hits:
            if h not in seen:
                seen.add(h)
                sel.append(h)
    return sel


__all__ = ["Experiment", "select_outputs"]
