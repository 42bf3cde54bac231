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
    """The bounded variables of a compiled model and how to evaluate them: states are
    read from the integrator's result, the others by a function of only the symbols
    they depend on (cheap per output point)."""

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
        x_index = {n: i for i, n in enumerate(dae.x)}
        self.state_rows = [(i, x_index[n]) for i, n in enumerate(self.names) if n in x_index]
        self.other_rows = [i for i, n in enumerate(self.names) if n not in x_index]
        self._f: ca.Function | None = None
        self._pick: list[list[int]] = [[], [], [], []]
        self._maps: dict[int, ca.Function] = {}
        if self.other_rows:
            rows = ca.vertcat(*[dae.exprs[idx[self.names[i]]] for i in self.other_rows])
            used = {s.name() for s in ca.symvar(rows)}
            groups = (dae.xs, dae.zs, dae.ps, dae.ds)
            self._pick = [[k for k in range(g.numel()) if g[k].name() in used]
                          for g in groups]
            ins = [ca.vertcat(*[g[k] for k in ks]) if ks else ca.SX(0, 1)
                   for g, ks in zip(groups, self._pick)]
            self._f = ca.Function("bounds", [*ins, dae.t], [rows])

    def values(self, dae: Any, xs: np.ndarray, zs: np.ndarray, ts: np.ndarray,
               d: np.ndarray, run: tuple[np.ndarray, dict[str, int]] | None = None
               ) -> np.ndarray:
        """The bounded variables (rows) at the points (columns) of a segment; `xs`, `zs`
        scaled by their nominals as the integrator holds them. `run`: the simulator's
        run-time outputs and their rows, when they hold the variables that are not
        states (compiled, so no evaluation here)."""
        n = xs.shape[1]
        out = np.empty((len(self.names), n))
        for i, k in self.state_rows:
            out[i] = xs[k] * dae.x_nom[k]
        if self._f is None:
            return out
        if run is not None and all(self.names[i] in run[1] for i in self.other_rows):
            vals, rows = run
            out[self.other_rows] = vals[[rows[self.names[i]] for i in self.other_rows]]
            return out
        m = self._maps.get(n)
        if m is None:
            m = self._maps[n] = self._f.map(n)
        px, pz, pp, pd = self._pick
        X = xs[px] * dae.x_nom[px, None] if px else np.zeros((0, n))
        Z = zs[pz] * dae.z_nom[pz, None] if pz else np.zeros((0, n))
        with np.errstate(all="ignore"):
            v = np.array(m(X, Z, dae.p0[pp], np.asarray(d)[pd], np.ravel(ts)))
        out[self.other_rows] = v.reshape(len(self.other_rows), n)
        return out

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
    run = getattr(sim, "_segs", None)
    runvals = (run[-1]["run"], sim.run_rows) if run and "run" in run[-1] and \
        run[-1]["run"].shape[1] == xs.shape[1] else None
    vals = b.values(sim.dae, xs, zs, np.asarray(ts), d, runvals)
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
