"""Where and why a simulation failed: the failure instant found by bisection (its
integrated points kept), and the state that was changing fastest or went non-finite."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .progress import quiet_solver


def locate(sim: Any, state: dict[str, np.ndarray], p: np.ndarray, cur: float, b: float,
           t_cur: float, exc: Exception) -> Any:
    """Find where in (cur, b) the integration fails, by bisection, and name it; the
    output points integrated on the way are kept in the error's `partial`."""
    from .simulate import SimulationError
    dae, crank = sim.dae, sim.exp.domain == "crank"
    lo, hi = cur, b
    x, z = state["x"].copy(), state["z"].copy()
    t_lo = t_cur
    kept: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    for _ in range(10):
        mid = 0.5 * (lo + hi)
        h = sim.step_out
        k = np.arange(math.floor((lo - sim.s0) / h + 1e-9) + 1,
                      math.ceil((mid - sim.s0) / h - 1e-9))
        pts = sim.s0 + h * k
        pts = pts[(pts > lo + 1e-9 * h) & (pts < mid - 1e-9 * h)]
        I = sim.integrator(np.concatenate([[0.0], (pts - lo) / (mid - lo), [1.0]]))
        extra = [mid - lo, 0.0] if crank else [lo, mid - lo]
        try:
            with quiet_solver():
                r = I(x0=sim._dyn_part(x), z0=z, p=np.concatenate(
                    [p, state["d"], extra, dae.x_nom, dae.z_nom]))
            xs = sim._full_states(x, r["xf"].full(), r["qf"].full())
            if not np.all(np.isfinite(xs)):
                raise RuntimeError("non-finite")
            zs = r["zf"].full().reshape(len(z), -1) if len(z) else \
                np.zeros((0, xs.shape[1]))
            if len(pts):
                kept.append((pts, xs[:, :-1], zs[:, :-1]))
            x, z = xs[:, -1], zs[:, -1] if len(z) else z
            t_lo = float(x[-1]) if crank else mid
            lo = mid
        except RuntimeError:
            if sim.interrupted():
                raise KeyboardInterrupt from None
            hi = mid
    where = f"t = {t_lo:.6g} s"
    if crank:
        where += f", crank angle = {math.degrees(lo):.2f} deg"
    else:
        ang = angle_of(sim, x)
        if ang is not None:
            where += f", crank angle = {ang:.2f} deg"
    why = culprit(sim, x, z, p, state["d"], lo, hi)
    msg = str(exc).strip().splitlines()
    reason = next((m for m in reversed(msg) if "CV_" in m or "IDA_" in m or "error" in
                   m.lower()), msg[-1] if msg else "integrator failure")
    err = SimulationError(f"simulation failed at {where}: {reason.strip()[:200]}"
                          + (f"; {why}" if why else ""))
    err.partial = kept
    return err


def angle_of(sim: Any, x: np.ndarray) -> float | None:
    if sim.exp.crank and sim.exp.crank in sim.dae.x:
        k = sim.dae.x.index(sim.exp.crank)
        return math.degrees(float(x[k] * sim.dae.x_nom[k]))
    return None


def culprit(sim: Any, x: np.ndarray, z: np.ndarray, p: np.ndarray, d: np.ndarray,
            lo: float, hi: float) -> str:
    """The state whose derivative is not finite, or the fastest-changing one."""
    dae = sim.dae
    try:
        extra = [hi - lo, 0.0] if sim.exp.domain == "crank" else [lo, hi - lo]
        r = sim.f(0.0, sim._dyn_part(x), z,
                  np.concatenate([p, d, extra, dae.x_nom, dae.z_nom]), [])
        dx = np.zeros(len(dae.x))
        dx[sim.dyn] = np.array(r[0]).ravel()[:len(sim.dyn)]
        if sim.quad:
            dx[sim.quad] = np.array(r[2]).ravel()
        xs = x[:len(dae.x)] * dae.x_nom
    except RuntimeError:
        return ""
    bad = [i for i in range(len(dx)) if not np.isfinite(dx[i])]
    if bad:
        n = dae.x[bad[0]]
        return f"the derivative of {n} is not finite (component {n.rsplit('.', 1)[0]})"
    if len(dx):
        i = int(np.argmax(np.abs(dx)))
        n = dae.x[i]
        return (f"fastest-changing state {n} = {xs[i]:.6g} {dae.units.get(n, '')} "
                f"(component {n.rsplit('.', 1)[0]})")
    return ""


__all__ = ["locate", "culprit", "angle_of"]
