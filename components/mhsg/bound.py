"""What any MHSG controller could reach under the machine's limits: the bounds of the
study's torque indices (docs/mhsg.md, "the bound"), on one cycle of the engine's torque
T (at the crank, N m) sampled on a uniform grid of N points, the limit L (at the MHSG
shaft, N m: min(T_max, P_max / |w_m|) at each sample) and the pulley ratio r.

Zero-lag TD bound. The MHSG torque u that a machine without lag and dead time would need
to give the least torque deviation of the total T + r u (the general index, shift by the
firing interval Delta = 720 deg / n_cyl; `indices.torque_deviation`), within its limits,
with a small weight on the MHSG torque that picks the cheapest of the best profiles::

    min_u |D (T + r u)|^2 + w |r u|^2    s.t.  -L <= u <= L,     D = I - S_Delta

D couples only the samples of equal phase in the firing interval (i = p + k q, k = N /
n_cyl, q = 0..n_cyl-1): the problem is k independent box-constrained least squares of
n_cyl unknowns each, solved exactly by scipy's bounded-variable least squares (BVLS,
Stark and Parker 1995). Without limits its optimum is the general target
u = (firing_mean(T) - T) / r (TD = 0). A controller with lag cannot beat it; the weight
(default 1e-9) changes TD by less than 1e-6 of itself.

Lag bound. The same problem for the first-order MHSG (time constant tau; its dead time is
compensated exactly in a periodic steady state by reading the profile ahead), y = G u,
solved by the limit-aware controller's `LimitAwareQP` on blocks of 4 samples (2 deg),
as that controller does: what a controller that knows T exactly could reach through the
machine's lag (weight 1e-9 instead of the controller's 1e-4).

PP bound. The least peak-to-peak of T + r u over |u| <= L has a closed form: a band
[m, M] is reachable iff every [T_i - r L_i, T_i + r L_i] meets it, so
PP_min = max(0, max_i (T_i - r L_i) - min_i (T_i + r L_i)).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import lsq_linear

from .indices import peak_to_peak, torque_deviation


def _grid(T: np.ndarray, L: np.ndarray, n_cyl: int) -> tuple[np.ndarray, np.ndarray]:
    """T and L on a grid whose length is a multiple of n_cyl (periodic linear
    resampling to the next multiple when it is not: the 0.5 deg grid of 1440 is one for
    n_cyl = 1-6, 8, 9, 10, 12)."""
    T = np.asarray(T, dtype=float)
    L = np.broadcast_to(np.asarray(L, dtype=float), T.shape).copy()
    N = len(T)
    if N % n_cyl == 0:
        return T, L
    N2 = n_cyl * math.ceil(N / n_cyl)
    x = np.arange(N2) * N / N2
    return (np.interp(x, np.arange(N), T, period=N),
            np.interp(x, np.arange(N), L, period=N))


def zero_lag_profile(T: np.ndarray, L: np.ndarray, ratio: float, n_cyl: int = 4,
                     weight: float = 1e-9) -> np.ndarray:
    """The MHSG torque of the zero-lag TD bound (module docstring) on the grid of T
    (resampled to a multiple of n_cyl when needed)."""
    if not ratio > 0:
        raise ValueError(f"the pulley ratio must be positive, not {ratio!r}")
    if np.any(np.asarray(L) < 0):
        raise ValueError("the MHSG limit must not be negative")
    T, L = _grid(T, L, n_cyl)
    N, m = len(T), n_cyl
    k = N // m
    if m == 1:          # TD of a one-cylinder engine is 0 for any trace
        return np.zeros(N)
    Dm = np.eye(m) - np.roll(np.eye(m), 1, axis=0)      # x_q - x_{q-1}
    A = np.vstack([ratio * Dm, math.sqrt(weight) * ratio * np.eye(m)])
    u = np.zeros(N)
    for p in range(k):
        idx = p + k * np.arange(m)
        b = np.concatenate([-Dm @ T[idx], np.zeros(m)])
        lo, hi = -L[idx], L[idx]
        if np.all(hi - lo <= 0):
            continue
        hi = np.maximum(hi, lo + 1e-300)
        u[idx] = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-14).x
    return np.clip(u, -L, L)


def lag_profile(T: np.ndarray, L: np.ndarray, ratio: float, a: float, n_cyl: int = 4,
                weight: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """The set-point u and the MHSG response y = G u of the lag bound (module docstring)
    for the lag factor a = exp(-dt / tau) of one sample dt of the grid of T (a length
    that `LimitAwareQP` takes: a multiple of n_cyl with at least 3 per interval)."""
    from .limit_aware import LimitAwareQP, lag_response
    qp = LimitAwareQP(len(T), n_cyl)
    u, _ = qp.solve(np.asarray(T, dtype=float), np.asarray(L, dtype=float), a,
                    float(ratio), float(weight))
    return u, lag_response(u, a)


def pp_bound(T: np.ndarray, L: np.ndarray, ratio: float) -> float:
    """The least peak-to-peak of T + r u over -L <= u <= L (closed form, module
    docstring)."""
    T = np.asarray(T, dtype=float)
    L = np.broadcast_to(np.asarray(L, dtype=float), T.shape)
    return float(max(0.0, np.max(T - ratio * L) - np.min(T + ratio * L)))


def bounds(T: np.ndarray, L: np.ndarray, w_m: np.ndarray, ratio: float, n_cyl: int = 4,
           tau: float | None = None, period: float | None = None) -> dict[str, Any]:
    """The study's bounds for the cycle T (crank torque without MHSG torque), the limit
    L and MHSG speed w_m (rad/s) at each sample: TD, PP and their reductions against T,
    and the mean |u w_m| of the zero-lag profile; with tau and the cycle's period, the
    lag bound's as well (`lag_` keys). Also the share of the cycle where the general
    target (firing_mean(T) - T) / r exceeds L (where the limits bind)."""
    from .indices import firing_mean
    T = np.asarray(T, dtype=float)
    td0, pp0 = torque_deviation(T, n_cyl), peak_to_peak(T)
    Tg, Lg = _grid(T, L, n_cyl)
    wg = np.interp(np.arange(len(Tg)) * len(T) / len(Tg), np.arange(len(T)),
                   np.broadcast_to(np.asarray(w_m, dtype=float), T.shape), period=len(T))
    u = zero_lag_profile(Tg, Lg, ratio, n_cyl)
    tot = Tg + ratio * u
    td, pp = torque_deviation(tot, n_cyl), peak_to_peak(tot)
    target = (firing_mean(Tg, n_cyl) - Tg) / ratio
    out: dict[str, Any] = {
        "torque_deviation": td,
        "torque_deviation_reduction": 1 - td / td0,
        "peak_to_peak": pp,
        "peak_to_peak_reduction": 1 - pp / pp0,
        "peak_to_peak_bound_reduction": 1 - pp_bound(T, L, ratio) / pp0,
        "mhsg_average_power": float(np.mean(np.abs(u * wg))),
        "target_beyond_limit_share": float(np.mean(np.abs(target) > Lg * (1 + 1e-9))),
    }
    if tau is not None and period is not None and tau > 0 and len(Tg) % (4 * n_cyl) == 0:
        # on blocks of 4 samples (2 deg on the 0.5 deg grid), as the limit-aware
        # controller: block means of T, block minima of L (its QP's size and conditioning)
        Tc, Lc = Tg.reshape(-1, 4).mean(axis=1), Lg.reshape(-1, 4).min(axis=1)
        a = math.exp(-period / len(Tc) / tau)
        _, yc = lag_profile(Tc, Lc, ratio, a, n_cyl)
        y = np.interp(np.arange(len(Tg)), np.arange(len(Tc)) * 4 + 1.5, yc, period=len(Tg))
        tot = Tg + ratio * y
        out["lag_torque_deviation_reduction"] = 1 - torque_deviation(tot, n_cyl) / td0
        out["lag_peak_to_peak_reduction"] = 1 - peak_to_peak(tot) / pp0
        out["lag_mhsg_average_power"] = float(np.mean(np.abs(y * wg)))
    return out
