"""The limit-aware MHSG set-point (MHSGController's method limit_aware): the QP of the
lag-aware torque-deviation objective within the MHSG's limits, solved exactly for its
circulant structure, and the periodic first-order lag it is built on."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import lapack

from .indices import firing_shift, shift_phase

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
