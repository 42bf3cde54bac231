"""Variable bounds checked during a run.

A component declares the range of a variable (`Variable("Pa", min=0)`: a pressure, a
temperature, a mass). The integrator does not know these ranges, so without a check a
pressure driven below zero runs on, through equations that have no meaning there, and
the run ends "successfully". After each integrator segment the simulator calls
`check_bounds`: every bounded variable is evaluated at the segment's output points and
the first value out of its range ends the run with a SimulationError that names the
time (and crank angle), the variable, its value and bound, and the component.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

#: how far beyond a bound a value may be (relative to the variable's nominal) before it
#: counts as out of range: integration noise on a bound that is reached exactly
SLACK = 1e-6


class Bounds:
    """The bounded variables of a compiled model and a function evaluating them."""

    def __init__(self, compiled: Any):
        dae, flat = compiled.dae, compiled.flat
        idx = {n: i for i, n in enumerate(dae.names)}
        self.names: list[str] = []
        lo, hi, nom = [], [], []
        for n, v in flat.vars.items():
            if v.kind != "var" or (v.min is None and v.max is None) or n not in idx:
                continue
            self.names.append(n)
            lo.append(-math.inf if v.min is None else float(v.min))
            hi.append(math.inf if v.max is None else float(v.max))
            nom.append(abs(v.nominal) or 1.0)
        self.lo, self.hi = np.array(lo), np.array(hi)
        self.slack = SLACK * np.array(nom)
        self.units = {n: dae.units.get(n, "1") for n in self.names}
        self.components = {n: flat.vars[n].component for n in self.names}
        self.types = {n: type(flat.components[c]).__name__
                      for n, c in self.components.items() if c in flat.components}
        self._f = None
        if self.names:
            rows = ca.vertcat(*[dae.exprs[idx[n]] for n in self.names])
            self._f = ca.Function("bounds", [dae.xs, dae.zs, dae.ps, dae.ds, dae.t], [rows])
        self._maps: dict[int, ca.Function] = {}

    def values(self, dae: Any, xs: np.ndarray, zs: np.ndarray, ts: np.ndarray,
               d: np.ndarray) -> np.ndarray:
        """The bounded variables (rows) at the points (columns) of a segment; `xs`, `zs`
        scaled by their nominals as the integrator holds them."""
        n = xs.shape[1]
        m = self._maps.get(n)
        if m is None:
            m = self._maps[n] = self._f.map(n)  # type: ignore[union-attr]
        nx = len(dae.x)
        X = xs[:nx] * dae.x_nom[:, None] if nx else np.zeros((0, n))
        Z = zs * dae.z_nom[:, None] if len(dae.z) else np.zeros((0, n))
        with np.errstate(all="ignore"):
            return np.array(m(X, Z, dae.p0, d, np.ravel(ts))).reshape(len(self.names), n)

    def first_violation(self, vals: np.ndarray) -> tuple[int, int] | None:
        """(variable, point) of the first value out of range, or None."""
        bad = (vals < (self.lo - self.slack)[:, None]) | (vals > (self.hi + self.slack)[:, None])
        bad |= ~np.isfinite(vals)
        if not bad.any():
            return None
        cols = np.where(bad.any(axis=0))[0]
        j = int(cols[0])
        return int(np.where(bad[:, j])[0][0]), j


def check_bounds(sim: Any, xs: np.ndarray, zs: np.ndarray, ts: Any, s: np.ndarray,
                 d: np.ndarray) -> None:
    """Raise SimulationError at the first output point of a segment where a bounded
    variable is out of its range (`sim`: the Simulator; `s`: the independent variable
    at the points, time or crank angle)."""
    from .simulate import SimulationError
    b = getattr(sim, "_bounds", None)
    if b is None:
        b = sim._bounds = Bounds(sim.c)
    if not b.names:
        return
    vals = b.values(sim.dae, xs, zs, np.asarray(ts), d)
    hit = b.first_violation(vals)
    if hit is None:
        return
    i, j = hit
    n, v = b.names[i], float(vals[i, j])
    unit = b.units[n]
    t = float(np.ravel(ts)[j])
    where = f"t = {t:.6g} s"
    if sim.exp.domain == "crank":
        where += f", crank angle = {math.degrees(float(s[j])):.2f} deg"
    if not math.isfinite(v):
        what = f"{n} is not a finite number"
    elif v < b.lo[i]:
        what = f"{n} = {v:.6g} {unit} is below its minimum {b.lo[i]:g} {unit}"
    else:
        what = f"{n} = {v:.6g} {unit} is above its maximum {b.hi[i]:g} {unit}"
    comp = b.components[n]
    raise SimulationError(f"simulation failed at {where}: {what} (component {comp} "
                          f"({b.types.get(n, '?')}): the model left the range where its "
                          "equations hold; check its parameters and start values)")
