"""The bound of the MHSG study (components/mhsg/bound.py, issue 16): what any controller
could reach under the machine's limits, against independent implementations (a
quasi-Newton method on the whole, undecomposed problem; the limit-aware controller's
banded active-set QP; a linear program) and analytic limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog, minimize

from cdasys.components.mhsg.bound import bounds, lag_profile, pp_bound, zero_lag_profile
from cdasys.components.mhsg.indices import firing_mean, firing_shift, torque_deviation

RATIO = 2.67


def _cda_like(N: int = 1440, n_cyl: int = 4, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A crank torque with a firing pulse every 360 deg (two cylinders of four firing)
    plus some harmonics, and a limit that varies with the angle (power over speed)."""
    rng = np.random.default_rng(seed)
    th = np.arange(N) * 4 * np.pi / N
    T = 25 + 180 * np.exp(-((np.mod(th, 2 * np.pi) - 0.5) / 0.35) ** 2) - 60 * np.cos(2 * th)
    T += sum(rng.normal(0, 8) * np.cos(h * th / 2 + rng.uniform(0, 6)) for h in range(1, 9))
    L = np.minimum(100.0, 10e3 / (RATIO * 104.7 * (1 + 0.05 * np.sin(th + 1.0))))
    return T, L * rng.uniform(0.15, 0.35)


def _objective(u: np.ndarray, T: np.ndarray, n_cyl: int, w: float) -> float:
    tot = T + RATIO * u
    d = tot - firing_shift(tot, n_cyl)
    return float(d @ d + w * RATIO ** 2 * (u @ u))


@pytest.mark.parametrize("n_cyl", [3, 4, 6])
def test_zero_lag_bound_against_a_quasi_newton_solve_of_the_whole_problem(n_cyl):
    """The per-phase BVLS optimum against L-BFGS-B on all N unknowns at once (the shift
    by FFT, no decomposition): objective within 1e-7 relative, and not worse."""
    T, L = _cda_like(720, n_cyl, seed=n_cyl)
    w = 1e-6
    u = zero_lag_profile(T, L, RATIO, n_cyl, weight=w)
    assert np.all(np.abs(u) <= L)

    def fg(x: np.ndarray) -> tuple[float, np.ndarray]:
        tot = T + RATIO * x
        d = tot - firing_shift(tot, n_cyl)
        # D^T d = d - S^T d (S^T: the shift back)
        g = 2 * RATIO * (d - firing_shift(d, n_cyl, k=-1)) + 2 * w * RATIO ** 2 * x
        return float(d @ d + w * RATIO ** 2 * (x @ x)), g
    ref = minimize(fg, np.zeros_like(T), jac=True, method="L-BFGS-B",
                   bounds=list(zip(-L, L)), options={"maxiter": 20000, "ftol": 1e-15,
                                                     "gtol": 1e-12, "maxcor": 50})
    J, J_ref = _objective(u, T, n_cyl, w), _objective(ref.x, T, n_cyl, w)
    assert J <= J_ref * (1 + 1e-9)
    assert J == pytest.approx(J_ref, rel=1e-7)
    # the limits bind: a real test of the constraints
    assert np.mean(np.abs(u) >= L * (1 - 1e-9)) > 0.05


def test_zero_lag_bound_against_the_limit_aware_qp_without_lag():
    """The limit-aware controller's QP (banded PDAS) with the lag gone (a -> 0: the
    response is the set-point one sample later) reaches the same optimal torque
    deviation: an independent solver of the same problem."""
    from cdasys.components.mhsg.limit_aware import LimitAwareQP, lag_response
    T, L = _cda_like(360, 4, seed=3)
    w = 1e-6
    u = zero_lag_profile(T, L, RATIO, 4, weight=w)
    a = 1e-12
    # the QP's set-point is bounded, its response y[i+1] = u[i]: give it the limits of
    # the sample its set-point lands on
    uq, info = LimitAwareQP(len(T), 4).solve(T, np.roll(L, -1), a, RATIO, w)
    assert info["converged"]
    y = lag_response(uq, a)
    assert np.max(np.abs(y - np.roll(uq, 1))) < 1e-9 * np.max(L)
    assert _objective(y, T, 4, w) == pytest.approx(_objective(u, T, 4, w), rel=1e-7)


def test_without_limits_the_bound_is_the_general_target():
    """Limits out of reach: the optimum is the general target (firing_mean(T) - T) / r
    and the torque deviation left is zero (to the small weight)."""
    T, _ = _cda_like(1440, 4)
    u = zero_lag_profile(T, np.full_like(T, 1e6), RATIO, 4, weight=1e-12)
    target = (firing_mean(T, 4) - T) / RATIO
    assert np.max(np.abs(u - target)) < 1e-6 * np.max(np.abs(target))
    assert torque_deviation(T + RATIO * u) < 1e-8 * torque_deviation(T)


def test_no_feasible_profile_beats_the_bound():
    """The clipped general target and random profiles within the limits give at least
    the bound's torque deviation."""
    T, L = _cda_like(1440, 4, seed=5)
    b = bounds(T, L, np.full_like(T, 280.0), RATIO, 4)
    td = torque_deviation(T) * (1 - b["torque_deviation_reduction"])
    clipped = np.clip((firing_mean(T, 4) - T) / RATIO, -L, L)
    assert torque_deviation(T + RATIO * clipped) >= td * (1 - 1e-9)
    rng = np.random.default_rng(1)
    for _ in range(20):
        u = np.clip(clipped + rng.normal(0, 0.2, T.shape) * L, -L, L)
        assert torque_deviation(T + RATIO * u) >= td * (1 - 1e-9)
    assert 0 < b["target_beyond_limit_share"] < 1


def test_pp_bound_against_a_linear_program():
    """The closed form of the least peak-to-peak against scipy's HiGHS on the LP
    min M - m s.t. m <= T_i + r u_i <= M, -L_i <= u_i <= L_i."""
    for seed in range(4):
        T, L = _cda_like(240, 4, seed=seed)
        L = L * (0.5 + seed)            # from binding everywhere to hardly binding
        n = len(T)
        # x = (u_0..u_{n-1}, m, M)
        c = np.r_[np.zeros(n), -1.0, 1.0]
        A = np.zeros((2 * n, n + 2))
        A[:n, :n] = -RATIO * np.eye(n)
        A[:n, n] = 1.0                               # m - r u_i <= T_i
        A[n:, :n] = RATIO * np.eye(n)
        A[n:, n + 1] = -1.0                          # r u_i - M <= -T_i
        b = np.r_[T, -T]
        res = linprog(c, A_ub=A, b_ub=b, bounds=[(-li, li) for li in L] + [(None, None)] * 2,
                      method="highs")
        assert res.status == 0
        assert pp_bound(T, L, RATIO) == pytest.approx(res.fun, abs=1e-7 * np.ptp(T))


def test_lag_bound_is_below_the_zero_lag_bound():
    """A machine with lag cannot do better than one without; with tau -> 0 (1e-5 s) the lag bound
    comes back to the zero-lag one."""
    T, L = _cda_like(1440, 4, seed=2)
    period = 0.12
    w = np.full_like(T, 280.0)
    b = bounds(T, L, w, RATIO, 4, tau=3e-3, period=period)
    assert b["lag_torque_deviation_reduction"] < b["torque_deviation_reduction"]
    fast = bounds(T, L, w, RATIO, 4, tau=1e-5, period=period)
    assert fast["lag_torque_deviation_reduction"] == pytest.approx(
        fast["torque_deviation_reduction"], abs=2e-3)
    Tc, Lc = T.reshape(-1, 4).mean(axis=1), L.reshape(-1, 4).min(axis=1)
    u, y = lag_profile(Tc, Lc, RATIO, math.exp(-period / 360 / 3e-3), 4)
    assert np.all(np.abs(u) <= Lc)


def test_a_grid_that_is_not_a_multiple_of_the_cylinders_is_resampled():
    T, L = _cda_like(1441, 4)
    u = zero_lag_profile(T, L, RATIO, 3)
    assert len(u) % 3 == 0 and len(u) >= 1441
    with pytest.raises(ValueError, match="pulley ratio"):
        zero_lag_profile(T, L, 0.0, 4)
