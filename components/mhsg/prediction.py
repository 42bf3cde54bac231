"""The next cycle's cylinder pressures from the firing schedule (MHSGController with
`predict: schedule`), for engines whose firing pattern changes from cycle to cycle
(skip-fire, a mode switch).

The controller's profile for the next cycle comes from an estimate of the engine torque
over it. By default (`predict: last_cycle`, the paper's way) that is the last cycle's
trace. Where the schedule (components/engine/schedule.py) says that an event of the next
cycle burns and the event of the same cylinder one cycle earlier did not, or the other
way round, the last cycle's trace is of the wrong kind: there this module puts the
pressure trace of the last event of that cylinder of the right kind (kept per cylinder
and kind, on the event's own crank angle from -360 to 360 deg about its firing TDC), or,
if the cylinder has had none, of the last such event of any cylinder. Everywhere else
the last cycle's trace is kept, so that with a steady pattern both ways agree.

Angles in degrees, absolute (from the start of the run); one cycle = 720 deg.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cdasys.components.engine.schedule import CYCLE_DEG, Schedule

STEP = 0.5
PHI = np.arange(-360.0, 360.0, STEP)     # an event's own angle about its firing TDC


def _event_tdc(theta: np.ndarray, tdc: float) -> np.ndarray:
    """The firing TDC of the event of a cylinder (TDC `tdc`) that holds angle theta:
    the nearest TDC, so that theta - TDC is in [-360, 360)."""
    return tdc + CYCLE_DEG * np.floor((theta - tdc + 360.0) / CYCLE_DEG)


def update_templates(store: dict[str, Any], sched: Schedule, tdc: np.ndarray,
                     theta: np.ndarray, p: np.ndarray) -> None:
    """Keep the traces of the events that lie whole in the history (theta, p: n_cyl x N,
    the last two cycles), per cylinder and kind (burned or not)."""
    tpl = store.setdefault("templates", {})
    lo, hi = theta[0], theta[-1]
    for i, t0 in enumerate(tdc):
        first = t0 + CYCLE_DEG * np.ceil((lo + 360.0 - t0) / CYCLE_DEG)
        for te in np.arange(first, hi - 360.0 + 1e-9, CYCLE_DEG):
            kind = sched.fires(i, float(te))
            tr = np.interp(te + PHI, theta, p[i])
            tpl[(i, kind)] = tr
            tpl[(-1, kind)] = tr


def predict(store: dict[str, Any], sched: Schedule, tdc: np.ndarray,
            theta_last: np.ndarray, p_last: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pressures over the next cycle (angles theta_last + 720) and a mask of where
    they differ in kind from the last cycle's (n_cyl x N, bool)."""
    hist = store.get("history")
    if hist is not None and abs(hist[0][-1] + STEP - theta_last[0]) < 2 * STEP:
        th = np.concatenate([hist[0], theta_last])
        pp = np.concatenate([hist[1], p_last], axis=1)
    else:
        th, pp = theta_last, p_last
    update_templates(store, sched, tdc, th, pp)
    store["history"] = (theta_last.copy(), p_last.copy())
    tpl = store["templates"]
    nxt = theta_last + CYCLE_DEG
    out = p_last.copy()
    changed = np.zeros(p_last.shape, dtype=bool)
    for i, t0 in enumerate(tdc):
        te = _event_tdc(nxt, t0)
        for e in np.unique(te):
            sel = te == e
            k_next, k_prev = sched.fires(i, float(e)), sched.fires(i, float(e) - CYCLE_DEG)
            if k_next == k_prev:
                continue
            tr = tpl.get((i, k_next), tpl.get((-1, k_next)))
            if tr is None:
                continue
            out[i, sel] = np.interp(nxt[sel] - e, PHI, tr)
            changed[i, sel] = True
    return out, changed
