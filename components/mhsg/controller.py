"""The in-cylinder-pressure-based MHSG torque controller of the paper (Eqs. 9-15), and a
limit-aware variant, as a sampled block run once per engine cycle."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg import lapack

from ..base import ComponentError, Parameter, RealInput, SampledBlock, TableOutput
from ..engine.friction_model import CHEN_FLYNN
from ..engine.schedule import SCHEDULE_ENGINE_PARAMETERS, FiringScheduleParameters, firing_peak_mean
from .indices import firing_mean, firing_shift, shift_phase
from .prediction import predict

N_GRID = 1440          # 0.5 deg over a 720 deg cycle
CYCLE = 4 * math.pi


def lead_response(Kc: float, tau: float, omega: float, w: np.ndarray) -> np.ndarray:
    """Frequency response of the phase-lead compensator of paper Eq. 15,
    T_c(s) = K_c (tau s + 1) / (omega tau s + 1), at angular frequencies w [rad/s]."""
    s = 1j * np.asarray(w, dtype=float)
    return Kc * (tau * s + 1.0) / (omega * tau * s + 1.0)


def periodic_filter(u: np.ndarray, period: float, response: Any) -> np.ndarray:
    """The periodic steady-state output of an LTI filter for a periodic input u sampled
    uniformly over one period [s]: each harmonic times the filter's response there."""
    U = np.fft.rfft(u)
    w = 2 * math.pi * np.fft.rfftfreq(len(u), d=period / len(u))
    return np.fft.irfft(U * response(w), n=len(u))


def slider_crank_torque(p: np.ndarray, theta: np.ndarray, B: float, S: float, l: float,
                        p_cc: float) -> np.ndarray:
    """Paper Eq. 9 with the rod angle: (p - p_cc) A R (sin theta + cos theta tan alpha)."""
    r = S / 2
    A = math.pi * B * B / 4
    sa = r / l * np.sin(theta)
    tan_a = sa / np.sqrt(1 - sa * sa)
    return (p - p_cc) * A * r * (np.sin(theta) + np.cos(theta) * tan_a)


def reciprocating_torque(w: np.ndarray, theta: np.ndarray, S: float, l: float,
                         m_rec: float) -> np.ndarray:
    """Inertia torque of a reciprocating mass: -m_rec w^2 s'(theta) s''(theta)."""
    from ..engine import geometry as geo
    return -m_rec * w ** 2 * np.asarray(geo.piston_velocity_factor(theta, S, l)) * \
        np.asarray(geo.piston_acceleration_factor(theta, S, l))


# -- the limit-aware QP: a box-constrained least squares with circulant structure -------
#
# The problem (MHSGController.limit_aware, on n samples of the cycle, m = n_cyl):
#
#     min_u  J(u) = |D (T + r y)|^2 + w |r y|^2,   y = G u,   -L <= u <= L,
#
# u the set-point, y the MHSG response through the periodic ZOH-exact first-order lag
# G (y[i+1] = a y[i] + (1 - a) u[i], a = exp(-dt / tau)), D = I - S_k the deviation of
# the total torque from its shift by one firing interval (k = n / m samples), r the pulley
# ratio, w the weight of the MHSG torque. G, D and S_k are circulant. The solver works
# with y as the unknown, where the problem is sparse:
#
#     min_y  1/2 y^T Q y + q^T y   s.t.   -L_i <= (E y)_i / (1 - a) <= L_i,
#     Q = 2 r^2 (D^T D + w I),  q = 2 r D^T D T,  (E y)_i = y[i+1] - a y[i]  (E = (1-a) G^-1)
#
# Numbering the samples i = p + k q by their phase p (0..k-1) in the firing interval and
# their interval q (0..m-1), D^T D couples only samples of equal phase: Q is block
# diagonal, k equal m x m blocks Q_b = 2 r^2 (L_m + w I) with L_m = (I - C)^T (I - C) the
# Laplacian of the m-cycle (C the cyclic shift of q). E couples neighbouring phases.

def lag_eigenvalues(a: float, n: int) -> np.ndarray:
    """The periodic, ZOH-exact first-order lag y[i+1] = a y[i] + (1 - a) u[i] (a =
    exp(-dt / tau)) on n samples of a cycle is the circulant y = G u; its eigenvalues at
    the rfft bins h = 0..n//2 are g_h = (1 - a) / (exp(i 2 pi h / n) - a) (the DFT of
    y[i+1] is exp(i 2 pi h / n) Y_h). |g_h| > 0 for 0 < a < 1: G is invertible."""
    w = 2 * np.pi * np.arange(n // 2 + 1) / n
    return (1 - a) / (np.exp(1j * w) - a)


def lag_response(u: np.ndarray, a: float) -> np.ndarray:
    """y = G u, the periodic steady state of y[i+1] = a y[i] + (1 - a) u[i] (by FFT)."""
    u = np.asarray(u, dtype=float)
    return np.fft.irfft(lag_eigenvalues(a, len(u)) * np.fft.rfft(u), n=len(u))


def limit_aware_objective(u: np.ndarray, T: np.ndarray, a: float, ratio: float,
                          weight: float, n_cyl: int = 4) -> float:
    """J(u) = |D (T + r G u)|^2 + w |r G u|^2 with D = I - (shift by 720 deg / n_cyl)."""
    y = float(ratio) * lag_response(u, a)
    tot = np.asarray(T, dtype=float) + y
    d = tot - firing_shift(tot, n_cyl)
    return float(d @ d + weight * (y @ y))


class LimitAwareQP:
    """The limit-aware QP (see the comment above this class) for n samples and n_cyl
    cylinders (n a multiple of n_cyl, n / n_cyl >= 3), solved exactly.

    Why this way. Eliminating y = G u gives a box-constrained linear least squares in u
    with a circulant Hessian H = G^T Q G (eigenvalues 2 r^2 |g_h|^2 (4 sin^2(pi h / m) +
    w)); but its condition number is 1e7-1e8 (only the small weight w acts on the firing
    orders, and the lag's gain falls to (1 - a)/(1 + a) at the Nyquist harmonic), which
    rules out first-order (projected gradient) methods, and an active-set method on it
    needs dense factorisations of up to n = 360 unknowns per step (O(n^3); on this shared
    machine OpenBLAS's threaded dense kernels of that size also stall at random for
    ~100 ms). Keeping y as the unknown makes the problem sparse instead: Q is block
    diagonal over the phases and the limits act on (E y) / (1 - a), E bidiagonal, so
    every linear system below is banded (bandwidth 3 m - 1, O(n m^2)) and solved by
    LAPACK's banded Cholesky, unthreaded, in microseconds; an exact active-set method is
    then cheap, and it warm-starts naturally from the last cycle's sets.

    Method: primal-dual active set (PDAS, a semismooth Newton method; Hintermueller,
    Ito, Kunisch, SIAM J. Optim. 13 (2003) 865). A guess of the sets, u_i = +L_i (status
    +1), -L_i (-1) or free (0), gives an equality-constrained QP in y,

        Q y + q + E_A^T lam = 0,   E_A y = (1 - a) u_A,

    solved through its Schur complement S lam = E_A y_0 - (1 - a) u_A, y_0 = -Q^-1 q,
    S = E_A Q^-1 E_A^T, then y = y_0 - Q^-1 E_A^T lam and u = E y / (1 - a) (u_A set
    exactly). Q^-1 is block diagonal over the phases and E couples neighbouring phases,
    so S is banded: bandwidth 3 m - 1 with the active samples ordered by phase in the
    zigzag 0, k-1, 1, k-2, ..., which puts the cyclic neighbours p, p+1 and k-1, 0 at
    most two blocks apart (LAPACK pbsv). The gradient of J in u is -(1 - a) lam on the
    active set and 0 on the free set (E = (1 - a) G^-1). The next guess: a free u beyond
    a bound goes to that bound, a bound u whose gradient points into the box (lam < 0 at
    +L, > 0 at -L) is freed. When the guess repeats, u satisfies the KKT conditions of
    the convex QP (to round-off): the optimum, unique since w > 0 and G is invertible.
    From the last cycle's sets PDAS takes one step in a converged run, a few while the
    engine settles (at most `warm_iter`, else as a cold start).

    Cold start: from a poor guess PDAS moves each edge of an active interval by about one
    sample per step (15-80 steps measured), so the first guess comes from Mehrotra's
    predictor-corrector interior point on the same structure (`_ipm`, 7-12 iterations
    whatever the sets, each one banded Cholesky of Q + B^T Sigma B), after which PDAS
    takes 1-3 steps to make the sets exact.

    Fallback: PDAS is not monotone for a Hessian that is not an M-matrix and may cycle
    (not seen here). If a guess repeats without convergence, or after `max_iter` steps,
    the QP goes to scipy's bounded-variable least squares (an exact active-set method;
    `lsq_linear(method="bvls")`) as 1/2 |R u + R^-1 c|^2 with R = H^(1/2) the circulant
    square root of the Hessian in u and c = G^T q: slow (dense, 1-2 s here), but exact.

    The solution satisfies the limits exactly (|u_i| <= L_i in floating point).
    """

    def __init__(self, n: int, n_cyl: int = 4, max_iter: int = 100, warm_iter: int = 8):
        m = int(n_cyl)
        if m < 1 or n % m or n // m < 3:
            raise ValueError(f"the limit-aware QP needs a grid of n = {n} samples that is a "
                             f"multiple of n_cyl = {n_cyl} with at least 3 samples per "
                             "firing interval")
        self.n, self.m, self.k = n, m, n // m
        self.max_iter = max_iter
        self.warm_iter = warm_iter
        k = self.k
        h = (k + 1) // 2
        order = np.empty(k, dtype=int)               # zigzag order of the phases
        order[0::2] = np.arange(h)
        order[1::2] = np.arange(k - 1, h - 1, -1)
        pos_p = np.empty(k, dtype=int)
        pos_p[order] = np.arange(k)
        i = np.arange(n)
        self.pos = pos_p[i % k] * m + i // k          # position of sample i in the order
        self.node = np.argsort(self.pos)              # sample at each position
        self.bw = 3 * m - 1
        # candidate pairs (i, j) of S: j of phase p(i)-1, p(i), p(i)+1, every q
        dp = np.array([-1, 0, 1])
        pj = (i[:, None, None] % k + dp[None, :, None]) % k
        qj = np.arange(m)[None, None, :]
        J = (pj + k * qj).reshape(n, -1)
        I = np.broadcast_to(i[:, None], J.shape)
        keep = self.pos[J] >= self.pos[I]              # the upper triangle
        self._I, self._J = I[keep], J[keep]
        C = np.roll(np.eye(m), 1, axis=0)
        self.Lm = (np.eye(m) - C).T @ (np.eye(m) - C)
        self._key: tuple[float, ...] | None = None
        self._a: float | None = None
        self._nxt = (i + 1) % n
        self._prv = (i - 1) % n
        # the band of K = Q + B^T Sigma B (the interior point's Newton matrix): Q couples
        # equal phases, B^T Sigma B the neighbours i, i+1
        same = self._J[(self._I % k) == (self._J % k)], self._I[(self._I % k) == (self._J % k)]
        self._QJ, self._QI = same
        pa, pb = self.pos[i], self.pos[self._nxt]
        self._nb_col = np.maximum(pa, pb)
        self._nb_row = self.bw - np.abs(pb - pa)

    # -- per problem: Q, S over all samples (banded, in position order) --------------------
    def _setup(self, a: float, ratio: float, weight: float) -> None:
        """Q_b, Q_b^-1, the band of Q, and the band of S = E Q^-1 E^T over all samples:
        S_ij = a^2 Qi(i, j) - a (Qi(i, j+1) + Qi(i+1, j)) + Qi(i+1, j+1), Qi the entries
        of Q^-1 (zero between different phases); the three parts are kept per (ratio,
        weight), S per a."""
        key = (ratio, weight)
        n, m, k, bw = self.n, self.m, self.k, self.bw
        if self._key != key:
            r = float(ratio)
            Qb = 2 * r * r * (self.Lm + weight * np.eye(m))
            self.Qb = Qb
            self.Qbinv = np.linalg.inv(Qb)

            def qinv(x: np.ndarray, z: np.ndarray) -> np.ndarray:
                same = (x % k) == (z % k)
                return np.where(same, self.Qbinv[x // k, z // k], 0.0)

            I, J = self._I, self._J
            I1, J1 = (I + 1) % n, (J + 1) % n
            off = self.pos[J] - self.pos[I]
            if np.any(off > bw):
                raise AssertionError("the Schur complement is wider than its band")
            parts = []
            for v in (qinv(I, J), qinv(I, J1) + qinv(I1, J), qinv(I1, J1)):
                band = np.zeros((bw + 1, n))
                band[bw - off, self.pos[J]] = v
                parts.append(band)
            self._S_parts = parts
            qb = np.zeros((bw + 1, n))
            QI, QJ = self._QI, self._QJ
            qb[bw - (self.pos[QJ] - self.pos[QI]), self.pos[QJ]] = Qb[QI // k, QJ // k]
            self.Q_band = qb
            self._key = key
            self._a = None
        if self._a != a:
            S1, S2, S3 = self._S_parts
            self.S_band = a * a * S1 - a * S2 + S3     # upper band storage, positions
            self._a = a

    def _apply_qinv(self, x: np.ndarray) -> np.ndarray:
        X = x.reshape(self.m, self.k)                 # X[q, p] = x[p + k q]
        return (self.Qbinv @ X).ravel()

    def solve(self, T: np.ndarray, L: np.ndarray, a: float, ratio: float, weight: float,
              status: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """The optimal set-point u (n values, |u| <= L) for the engine torque T (crank
        side, n values) and limits L > 0; `status` the active sets of a previous solve
        (warm start). Returns u and {status, iterations, method, converged, objective}:
        PDAS from `status` (at most `warm_iter` steps); without it, or if that does not
        converge, the interior point for the sets and PDAS from there; BVLS if PDAS
        cycles."""
        n, m = self.n, self.m
        T = np.asarray(T, dtype=float)
        L = np.asarray(L, dtype=float)
        if T.shape != (n,) or L.shape != (n,):
            raise ValueError(f"T and L must have {n} values")
        if not np.all(L >= 0):
            raise ValueError("the limits must not be negative")
        if not 0.0 < a < 1.0:
            raise ValueError(f"the lag factor a = exp(-dt/tau) must be in (0, 1), not {a}")
        if not weight > 0.0:
            raise ValueError("the weight must be positive (else the firing orders of the "
                             "MHSG torque are free and the optimum is not unique)")
        a = float(a)
        r = float(ratio)
        self._setup(a, r, float(weight))
        q = (2 * r * (self.Lm @ T.reshape(m, self.k))).ravel()
        y0 = -self._apply_qinv(q)                      # the unconstrained optimum in y
        Ey0 = y0[self._nxt] - a * y0
        iters = {"pdas": 0, "ipm": 0}
        if status is not None and len(status) == n:
            u, st, ok = self._pdas(L, a, y0, Ey0, status, self.warm_iter, iters)
            if ok:
                return u, self._info(u, T, a, r, weight, st, iters, "pdas", True)
        st = self._ipm(L, a, q, iters)
        u, st, ok = self._pdas(L, a, y0, Ey0, st, self.max_iter, iters)
        if ok:
            return u, self._info(u, T, a, r, weight, st, iters, "ipm+pdas", True)
        return self._bvls(T, L, a, r, weight, iters)

    def _pdas(self, L: np.ndarray, a: float, y0: np.ndarray, Ey0: np.ndarray,
              status: np.ndarray, max_iter: int, iters: dict[str, int]
              ) -> tuple[np.ndarray, np.ndarray, bool]:
        """PDAS steps from `status`: (u, status, converged)."""
        n = self.n
        tol_u = 1e-10 * float(np.max(L)) if np.max(L) > 0 else 0.0
        status = np.asarray(status, dtype=np.int8).copy()
        seen: set[bytes] = set()
        bw = self.bw
        nxt, prv = self._nxt, self._prv
        d_idx = np.arange(bw + 1)
        u = y0
        for _ in range(max_iter):
            iters["pdas"] += 1
            b = np.where(status > 0, L, -L)
            A = self.node[status[self.node] != 0]          # active samples, in position order
            y = y0
            lam_full = np.zeros(n)
            nA = len(A)
            if nA:
                P = self.pos[A]
                bwA = min(bw, nA - 1)
                # S restricted to A, upper band storage: ab[bwA - d, r + d] = S[A_r, A_r+d]
                rd = np.arange(nA)[None, :] - d_idx[:bwA + 1, None]      # r = col - d
                ok = rd >= 0
                Pr = P[np.where(ok, rd, 0)]
                off = P[None, :] - Pr
                ok &= off <= bw
                ab = np.where(ok, self.S_band[bw - np.where(ok, off, 0), P[None, :]], 0.0)
                ab = ab[::-1]
                rhs = Ey0[A] - (1 - a) * b[A]
                _, lam, info = lapack.dpbsv(ab, rhs, lower=0, overwrite_ab=1, overwrite_b=1)
                if info != 0:
                    raise np.linalg.LinAlgError(f"pbsv info {info}")
                lam_full[A] = lam
                # E^T lam: (E^T lam)_i = lam_{i-1} - a lam_i
                y = y0 - self._apply_qinv(lam_full[prv] - a * lam_full)
            u = (y[nxt] - a * y) / (1 - a)
            act = status != 0
            u[act] = b[act]
            new = status.copy()
            free = ~act
            new[free & (u > L + tol_u)] = 1
            new[free & (u < -L - tol_u)] = -1
            new[(status > 0) & (lam_full < 0)] = 0
            new[(status < 0) & (lam_full > 0)] = 0
            if np.array_equal(new, status):
                return np.clip(u, -L, L), status, True
            key = new.tobytes()
            if key in seen:
                break
            seen.add(key)
            status = new
        return u, status, False

    def _ipm(self, L: np.ndarray, a: float, q: np.ndarray, iters: dict[str, int],
             max_iter: int = 60, tol: float = 1e-7) -> np.ndarray:
        """Mehrotra's predictor-corrector interior point for the QP in y, for a guess of
        the active sets (where a bound's multiplier, scaled, exceeds its slack). The
        constraints A y <= h, A = [B; -B], h = [L; L] (B = E / (1 - a), u = B y), with
        slacks s = h - A y > 0 and multipliers mu > 0; each Newton step is reduced to

            (Q + A^T D A) dy = -r_d - A^T ((mu r_p - r_c) / s),   D = mu / s,

        r_d = Q y + q + A^T mu, r_p = A y + s - h, r_c = s mu - sigma gap: a banded
        matrix (A^T D A = B^T (D_1 + D_2) B couples neighbours, Q equal phases) of
        bandwidth 3 m - 1 in the phase order, by LAPACK's banded Cholesky (pbtrf/pbtrs).
        Stops at a relative gap and residuals of `tol`: the sets need not be exact, the
        PDAS steps after it make them so."""
        n, m, k, bw = self.n, self.m, self.k, self.bw
        nxt, prv, pos, node = self._nxt, self._prv, self.pos, self.node
        c1 = 1.0 / (1.0 - a)
        Qb = self.Qb
        ls = float(np.max(L))
        if ls <= 0.0:
            return np.ones(n, dtype=np.int8)             # u = 0: every bound active
        h = np.maximum(np.concatenate([L, L]), 1e-6 * ls)  # (an interior for L = 0)
        y = np.zeros(n)
        s = h.copy()
        # multipliers of the size of the gradient in u at u = 0 (G^T q)
        cu = np.fft.irfft(np.conj(lag_eigenvalues(a, n)) * np.fft.rfft(q), n=n)
        mu0 = max(float(np.max(np.abs(cu))), 1e-12)
        mu = np.full(2 * n, mu0)
        gap0 = float(s @ mu) / (2 * n)
        rd0 = max(float(np.max(np.abs(q))), 1e-300)
        for _ in range(max_iter):
            iters["ipm"] += 1
            By = (y[nxt] - a * y) * c1
            dmu = mu[:n] - mu[n:]
            rd = (Qb @ y.reshape(m, k)).ravel() + q + (dmu[prv] - a * dmu) * c1
            rp = np.concatenate([By, -By]) + s - h
            gap = float(s @ mu) / (2 * n)
            if gap < tol * gap0 and np.max(np.abs(rd)) < tol * rd0 and \
                    np.max(np.abs(rp)) < tol * ls:
                break
            D = mu / s
            sig = (D[:n] + D[n:]) * (c1 * c1)
            K = self.Q_band.copy()
            K[bw, pos] += sig[prv] + a * a * sig
            K[self._nb_row, self._nb_col] -= a * sig
            cK, info = lapack.dpbtrf(K, lower=0, overwrite_ab=1)
            if info != 0:
                break
            sm = s * mu
            step = np.empty(4 * n)
            ds = dm = dy = np.zeros(0)
            sigma = 0.0
            for corrector in (False, True):
                rc = sm + ds * dm - sigma * gap if corrector else sm
                w = (mu * rp - rc) / s
                dw = w[:n] - w[n:]
                rhs = -rd - (dw[prv] - a * dw) * c1
                dy = lapack.dpbtrs(cK, rhs[node], lower=0)[0][pos]
                Bdy = (dy[nxt] - a * dy) * c1
                ds = -rp - np.concatenate([Bdy, -Bdy])
                dm = (-rc - mu * ds) / s
                # the longest step that keeps s and mu positive
                step[:2 * n] = ds / s
                step[2 * n:] = dm / mu
                al = min(1.0, -1.0 / min(float(np.min(step)), -1e-300))
                if not corrector:
                    gap_aff = float((s + al * ds) @ (mu + al * dm)) / (2 * n)
                    sigma = (gap_aff / gap) ** 3
            al *= 0.995
            y = y + al * dy
            s = s + al * ds
            mu = mu + al * dm
        act = mu * ls > s * mu0
        return np.where(act[:n], 1, np.where(act[n:], -1, 0)).astype(np.int8)

    def _info(self, u: np.ndarray, T: np.ndarray, a: float, r: float, weight: float,
              status: np.ndarray, iters: dict[str, int], method: str, converged: bool
              ) -> dict[str, Any]:
        """The solver's information, with the objective J(u) of the u it returns."""
        return {"status": status, "iterations": dict(iters), "method": method,
                "converged": converged,
                "objective": limit_aware_objective(u, T, a, r, weight, self.m)}

    def _bvls(self, T: np.ndarray, L: np.ndarray, a: float, r: float, weight: float,
              iters: dict[str, int]) -> tuple[np.ndarray, dict[str, Any]]:
        """The fallback: J(u) = J_0 + c^T u + 1/2 u^T H u = 1/2 |R u + R^-1 c|^2 + const,
        H = G^T Q G with eigenvalues 2 r^2 |g_h|^2 (|d_h|^2 + w), c = G^T q, by BVLS."""
        from scipy.optimize import lsq_linear
        n = self.n
        g = lag_eigenvalues(a, n)
        d2 = np.abs(1.0 - shift_phase(n, self.m)) ** 2
        lam = 2 * r * r * np.abs(g) ** 2 * (d2 + weight)
        c = np.fft.irfft(2 * r * np.conj(g) * d2 * np.fft.rfft(T), n=n)
        rcol = np.fft.irfft(np.sqrt(lam), n=n)
        i = np.arange(n)
        R = rcol[(i[:, None] - i[None, :]) % n]
        rhs = -np.fft.irfft(np.fft.rfft(c) / np.sqrt(lam), n=n)
        res = lsq_linear(R, rhs, bounds=(-L, L), method="bvls", tol=1e-14, max_iter=20 * n)
        u = np.clip(res.x, -L, L)
        grad = np.fft.irfft(lam * np.fft.rfft(u), n=n) + c
        gt = 1e-9 * max(float(np.max(np.abs(grad))), 1e-300)
        status = np.where((u >= L) & (grad < gt), 1,
                          np.where((u <= -L) & (grad > -gt), -1, 0)).astype(np.int8)
        return u, self._info(u, T, a, r, weight, status, iters, "bvls", bool(res.success))


class MHSGController(FiringScheduleParameters, SampledBlock):
    """In-cylinder-pressure-based MHSG torque controller (paper Sec. 4), once per cycle.

    From the last cycle's cylinder pressures, sampled every 0.5 deg (`resolution`), and
    crank speed:

    1. engine torque (Eqs. 9-13): TQ_ind = sum_i (p_i - p_cc) A R (sin t_i + cos t_i
       tan a_i); TQ_iner = -I_eff dw/dt; FMEP = C0 + C1 PcylMax + C2 N + C3 N^2 (Chen-
       Flynn, the mean of the firing cylinders' peaks, the cycle's mean speed);
       TQ_fric = -FMEP V_d / (4 pi); TQ_eng = TQ_ind + TQ_iner + TQ_fric (+ the inertia
       torque of the reciprocating masses when m_rec > 0, which Eq. 9-13 leave out);
    2. desired crank-side torque (Eq. 14): TQ_des = (TQ_eng(t - 180 deg) - TQ_eng(t)) / 2,
       at the MHSG shaft TQ_des / ratio;
    3. dynamic compensation, for the next complete cycle: the profile is advanced by the
       MHSG dead time T_d (in angle, from the current cycle period) and passed through
       the phase-lead compensator K_c (tau s + 1)/(omega tau s + 1) (Eq. 15), which cancels
       the MHSG's lag pole; both as the periodic steady state (harmonic by harmonic).

    method = "paper": the above, literally (Eq. 14 is of the paper's four-cylinder engine:
    n_cyl = 4). Where the profile needs more than the MHSG can give, the MHSG clips the
    (lead-compensated) set-point and the reduction falls.
    method = "general": step 2 for any engine of n_cyl evenly spaced cylinders, firing
    interval Delta = 720 deg / n_cyl, and any deactivation pattern: the engine torque made
    equal to its mean over the n_cyl firing-interval shifts,

        TQ_des(t) = mean_{k=0..n_cyl-1} TQ_eng(t - k Delta) - TQ_eng(t)

    (`indices.firing_mean`; at the MHSG shaft / ratio), the least MHSG torque (in the
    RMS sense: the mean of the shifts is an orthogonal projection) that makes the total
    repeat every firing interval; then step 3. For n_cyl = 4 and a trace that repeats
    every 360 deg (two cylinders 360 deg apart deactivated, the paper's CDA mode, or
    a cycle with no 720 deg order) it is Eq. 14: the mean of T(t), T(t - 180), T(t - 360)
    = T(t), T(t - 540) = T(t - 180) is (T(t) + T(t - 180)) / 2.
    method = "limit_aware": steps 2 and 3's lead are replaced by the set-point, within
    +-T_max and +-P_max / w_m at every angle (w_m from the last cycle's speed), whose
    first-order MHSG response minimises the torque deviation (the general index, shift by
    Delta) of TQ_eng + ratio * T_m over the cycle, with a small weight on the MHSG torque
    (the cheapest of the best profiles): a box-constrained least squares on a 2 deg grid,
    solved exactly by `LimitAwareQP` (banded primal-dual active set, warm-started from
    the last cycle; interior point for a cold start). Without limits and lag and with the
    weight -> 0 its MHSG torque is the general target. The dead-time advance follows.
    method = "none": no MHSG torque.

    n_cyl (default 4) must equal the length of theta_tdc, the firing TDCs evenly spaced.
    With an engine: section in the netlist, n_cyl, theta_tdc, V_d and the schedule
    (mode, cda_cylinders, switch_cycles, skip_fire, skip_from) are its engine data.

    predict = "last_cycle" (default): the engine torque of the next cycle is the last
    cycle's; "schedule": where the firing schedule (skip-fire, a mode switch) changes a
    cylinder's event from burning to not or back, its pressure is the last trace of its
    kind instead (components/mhsg/prediction.py).

    Output: `profile`, the MHSG set-point over the next cycle (1440 values from 0 deg).
    The last estimate of the engine torque is kept in `state["estimate"]`.
    """

    engine_parameters = {"n_cyl": "cylinders", "theta_tdc": "tdc", "V_d": "displacement",
                         **SCHEDULE_ENGINE_PARAMETERS}
    method = Parameter(kind="str", default="paper",
                       choices=("none", "paper", "general", "limit_aware"),
                       description="which controller")
    n_cyl = Parameter(kind="int", default=4, description="number of cylinders (evenly "
                      "spaced: the firing interval is 720 deg / n_cyl)")
    n = Parameter(kind="int", default=N_GRID, description="number of profile values")
    B = Parameter("m", 0.072, "bore")
    S = Parameter("m", 0.097, "stroke")
    l_rod = Parameter("m", 0.1522, "connecting rod")
    p_cc = Parameter("Pa", 1e5, "crankcase pressure")
    theta_tdc = Parameter("rad", [0.0, 3 * math.pi, math.pi, 2 * math.pi],
                          "firing TDC of each cylinder (1-3-4-2)", kind="array",
                          structural=True)
    m_rec = Parameter("kg", 0.0, "reciprocating mass per cylinder in the estimate")
    I_eff = Parameter("kg*m^2", 0.12, "effective inertia of the crank (Eq. 10)")
    V_d = Parameter("m^3", 1.58e-3, "engine displacement")
    # the engine's friction (ChenFlynnFriction): the same coefficients
    C0 = Parameter("Pa", CHEN_FLYNN[0], "Chen-Flynn constant")
    C1 = Parameter("1", CHEN_FLYNN[1], "Chen-Flynn coefficient of PcylMax")
    C2 = Parameter("Pa*s/rad", CHEN_FLYNN[2], "Chen-Flynn speed")
    C3 = Parameter("Pa*s^2/rad^2", CHEN_FLYNN[3], "Chen-Flynn speed squared")
    ratio = Parameter("1", 2.67, "pulley ratio")
    T_max = Parameter("N*m", 100.0, "MHSG torque limit")
    P_max = Parameter("W", 10e3, "MHSG power limit")
    tau = Parameter("s", 3e-3, "MHSG time constant (cancelled by the lead)")
    T_d = Parameter("s", 2e-3, "MHSG dead time (compensated by the shift)")
    Kc = Parameter("1", 1.0, "lead gain K_c")
    omega = Parameter("1", 0.1, "lead attenuation factor (0 < omega < 1)", min=0.0, max=1.0)
    weight = Parameter("1", 1e-4, "limit-aware: weight of the MHSG torque")
    predict = Parameter(kind="str", default="last_cycle", choices=("last_cycle", "schedule"),
                        description="the next cycle's torque: the last cycle's, or from "
                        "the firing schedule where it changes")
    injection_lead = Parameter("rad", math.radians(300.0), "injection before firing TDC "
                               "(the Cylinder's SOI 420 deg): the cycle of an event's fuel")
    p = RealInput("Pa", "cylinder pressures (sensors), one per cylinder", size="n_cyl")
    w = RealInput("rad/s", "crank speed")
    profile = TableOutput("N*m", size="n", description="MHSG torque set-point, next cycle")

    # -- the parts, usable on their own ------------------------------------------------
    def engine_torque(self, theta: np.ndarray, p: np.ndarray, w: np.ndarray,
                      t: np.ndarray, burned: np.ndarray | None = None,
                      ahead: float = 0.0) -> dict[str, np.ndarray]:
        """Eqs. 9-13 on one cycle: theta (absolute crank angle), p (n_cyl x N), w, t;
        `burned` the cylinders whose peaks are firing ones (Chen-Flynn's PcylMax; default:
        by the schedule, as the engine's CycleMonitor, for the events `ahead` deg after
        those of theta: a prediction of the next cycle)."""
        P = self.param
        tdc = np.asarray(P["theta_tdc"], dtype=float)
        ind = np.zeros_like(theta)
        rec = np.zeros_like(theta)
        for i in range(p.shape[0]):
            th = theta - tdc[i]
            ind += slider_crank_torque(p[i], th, P["B"], P["S"], P["l_rod"], P["p_cc"])
            if P["m_rec"] > 0:
                rec += reciprocating_torque(w, th, P["S"], P["l_rod"], P["m_rec"])
        dw_dt = w * np.gradient(w, theta)           # dw/dt = w dw/dtheta
        iner = -P["I_eff"] * dw_dt
        peaks, fired = self.event_peaks(np.degrees(tdc), np.degrees(theta), p, ahead)
        if burned is None:
            burned = fired
        N_mean = float(np.trapezoid(w, t) / (t[-1] - t[0]))
        fmep = P["C0"] + P["C1"] * firing_peak_mean(peaks, burned) + \
            P["C2"] * N_mean + P["C3"] * N_mean ** 2
        fric = -fmep * P["V_d"] / (4 * math.pi) * np.ones_like(theta)
        return {"indicated": ind, "reciprocating": rec, "inertia": iner, "friction": fric,
                "engine": ind + rec + iner + fric}

    def check_parameters(self) -> None:
        n_cyl = int(self.param["n_cyl"])
        tdc = np.atleast_1d(np.asarray(self.param["theta_tdc"], dtype=float))
        if n_cyl < 1 or len(tdc) != n_cyl:
            raise ComponentError(f"theta_tdc has {len(tdc)} angles for n_cyl = {n_cyl}",
                                 self.name, "give one firing TDC per cylinder")
        d = np.diff(np.sort(np.mod(np.degrees(tdc), 720.0)))
        gaps = np.append(d, 720.0 - np.sum(d))
        if not np.allclose(gaps, 720.0 / n_cyl, atol=1e-6):
            raise ComponentError(f"theta_tdc is not evenly spaced by 720 deg / n_cyl = "
                                 f"{720.0 / n_cyl:g} deg", self.name, "the torque targets "
                                 "shift by the firing interval of an evenly firing engine")
        meth = self.param["method"]
        if meth == "paper" and n_cyl != 4:
            raise ComponentError(f"method paper is Eq. 14 of the four-cylinder engine; this "
                                 f"one has n_cyl = {n_cyl}", self.name,
                                 "use method: general (the same for four cylinders)")
        n = int(self.param["n"])
        if meth == "limit_aware" and not self.param["weight"] > 0:
            raise ComponentError("the limit-aware QP needs a positive weight", self.name,
                                 "the default is 1e-4")
        if meth == "limit_aware" and (n % 4 or (n // 4) % n_cyl or n // 4 // n_cyl < 3):
            raise ComponentError(f"the limit-aware QP's grid of n / 4 = {n / 4:g} points "
                                 f"is not a multiple of n_cyl = {n_cyl}", self.name,
                                 "n must be a multiple of 4 n_cyl (the default 1440 is, for "
                                 "n_cyl = 1-6, 8, 9, 10, 12, ...)")

    @property
    def cylinders(self) -> int:
        """The engine's number of cylinders, n_cyl (the firing interval: 720 deg / n_cyl)."""
        return int(self.param["n_cyl"])

    def paper_target(self, T_eng: np.ndarray) -> np.ndarray:
        """Eq. 14 at the MHSG shaft: (T_eng(theta - 180 deg) - T_eng(theta)) / 2 / ratio,
        the shift a quarter of the samples (the four-cylinder's firing interval)."""
        k = len(T_eng) // 4
        return 0.5 * (np.roll(T_eng, k) - T_eng) / self.param["ratio"]

    def general_target(self, T_eng: np.ndarray) -> np.ndarray:
        """The general target at the MHSG shaft: (mean_k T_eng(theta - k Delta) -
        T_eng(theta)) / ratio, k = 0..n_cyl-1, Delta = 720 deg / n_cyl."""
        return (firing_mean(T_eng, self.cylinders) - np.asarray(T_eng, dtype=float)) / \
            self.param["ratio"]

    def desired(self, T_eng: np.ndarray, method: str | None = None) -> np.ndarray:
        """The desired MHSG torque of `method` (default: the block's): Eq. 14 for
        "paper", the general target for "general" and "limit_aware" (its unconstrained,
        lag-free limit)."""
        meth = method or self.param["method"]
        if meth == "paper":
            return self.paper_target(T_eng)
        return self.general_target(T_eng)

    def limits(self, w: np.ndarray) -> np.ndarray:
        wm = np.abs(w) * self.param["ratio"]
        return np.minimum(self.param["T_max"], self.param["P_max"] / np.maximum(wm, 1.0))

    def limit_aware(self, T_eng: np.ndarray, L: np.ndarray, period: float) -> np.ndarray:
        """The set-point within the limits whose MHSG response minimises the torque
        deviation of T_eng + ratio * T_m over the cycle, plus weight * |ratio T_m|^2: the
        QP of `LimitAwareQP` on a 2 deg grid (block means of T_eng, block minima of L, the
        lag factor a = exp(-(period / n_c) / tau)), warm-started with the last cycle's
        active sets (kept in state["qp"]). Returns the set-point at the MHSG (before its
        dead time) on the fine grid: linear between the 2 deg values, within +-L."""
        m = 4
        T_eng = np.asarray(T_eng, dtype=float)
        L = np.asarray(L, dtype=float)
        Tc = T_eng.reshape(-1, m).mean(axis=1)
        Lc = L.reshape(-1, m).min(axis=1)
        nc = len(Tc)
        a = math.exp(-period / nc / float(self.param["tau"]))
        key = (nc, self.cylinders)
        qp = self.__dict__.get("_qp")
        if qp is None or (qp.n, qp.m) != key:
            qp = self.__dict__["_qp"] = LimitAwareQP(nc, self.cylinders)
        state = getattr(self, "state", None)
        prev = state.get("qp") if isinstance(state, dict) else None
        warm = prev.get("status") if isinstance(prev, dict) else None
        uc, info = qp.solve(Tc, Lc, a, float(self.param["ratio"]),
                            float(self.param["weight"]), status=warm)
        if isinstance(state, dict):
            state["qp"] = info
        grid_c = np.arange(nc) * m + (m - 1) / 2        # the centres of the blocks
        u = np.interp(np.arange(len(T_eng)), grid_c, uc, period=len(T_eng))
        return np.clip(u, -L, L)

    def compensate(self, y: np.ndarray, period: float, lead: bool = True) -> np.ndarray:
        """Delay advance and (with `lead`) the phase lead of Eq. 15, as the periodic
        steady state."""
        P = self.param

        def response(w: np.ndarray) -> np.ndarray:
            c = lead_response(P["Kc"], P["tau"], P["omega"], w) if lead else 1.0
            return c * np.exp(1j * w * P["T_d"])

        return periodic_filter(y, period, response)

    # -- the sampled block ---------------------------------------------------------------
    def update(self, t, inputs, buffers):
        P = self.param
        n = int(P["n"])
        ang = buffers.get("angle")
        if P["method"] == "none" or ang is None or ang[-1] - ang[0] < CYCLE - 1e-6:
            return {"profile": np.zeros(n)}
        grid = ang[-1] - CYCLE + np.arange(n) * CYCLE / n
        p = np.atleast_2d(buffers["p"])
        if p.shape[0] != self.cylinders:
            raise ValueError(f"{self.name}: {p.shape[0]} cylinder pressures for n_cyl = "
                             f"{self.cylinders}")
        pg = np.array([np.interp(grid, ang, pi) for pi in p])
        if P["predict"] == "schedule":
            pg, changed = predict(self.state, self.schedule, np.degrees(P["theta_tdc"]),
                                  np.degrees(grid), pg)
            self.state["predicted_share"] = float(np.mean(changed))
        wg = np.interp(grid, ang, buffers["w"])
        tg = np.interp(grid, ang, buffers["t"])
        # the friction estimate of the cycle predicted: the schedule's next cycle, or
        # (predict last_cycle) the one just finished
        ahead = 720.0 if P["predict"] == "schedule" else 0.0
        parts = self.engine_torque(grid, pg, wg, tg, ahead=ahead)
        self.state["estimate"] = {"angle": grid, **parts}
        period = float(buffers["t"][-1] - buffers["t"][0])
        if P["method"] == "limit_aware":
            u = self.limit_aware(parts["engine"], self.limits(wg), period)
            self.state["desired"] = u
            return {"profile": self.compensate(u, period, lead=False)}
        y = self.desired(parts["engine"])           # Eq. 14 (paper) or the general target
        self.state["desired"] = y
        return {"profile": self.compensate(y, period)}
