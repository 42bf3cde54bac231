"""The fit of the flame multipliers (`calibrate.py`): the objective of each operating
point as tasks that run on the workers (the closed cycle's squared error on a grid of
multipliers, its residual and sensitivities, the start's pegging, the cycle-to-cycle
variation's gradient, the full trace), the `Problem` they make together, the paper's
grid search and the gradient-based least-squares fit."""

from __future__ import annotations

import itertools
import math
import time
from typing import Any

import numpy as np

from cdasys.components.engine.analysis import analyze_cycle

from .closed_cycle import (
    CCV_VARIED,
    MULTIPLIERS,
    ClosedCycleSpec,
    ccv_nodes,
    closed_cycle,
    splice,
)
from .parallel import Workers
from .pressure_data import PressureData

#: ranges of the multipliers (physics-notes.md: typical ranges, unverified)
BOUNDS = {"C_DE": (0.5, 1.5), "C_FKG": (0.5, 3.0), "C_TFS": (0.5, 2.0), "C_TLS": (0.3, 2.0)}


# -- tasks (run in workers) ------------------------------------------------------------

def task_sse(spec: ClosedCycleSpec, p_meas: np.ndarray, combos: np.ndarray,
             sigma: float = 0.0) -> dict[str, Any]:
    """Mean squared residual (bar^2) for each row of `combos` at one point."""
    t0 = time.perf_counter()
    cc = closed_cycle(spec)
    sse = np.empty(len(combos))
    for i, C in enumerate(combos):
        r = (cc.mean_trace(C, sigma) - p_meas) / 1e5
        sse[i] = float(np.mean(r * r)) if np.all(np.isfinite(r)) else np.inf
    return {"sse": sse, "runs": len(combos) * len(ccv_nodes(sigma)[1]),
            "time": time.perf_counter() - t0}


def task_residual(spec: ClosedCycleSpec, p_meas: np.ndarray, C: np.ndarray, jac: bool,
                  sigma: float = 0.0) -> dict[str, Any]:
    """The point's residual r_k, or (jac) its Jacobian from forward sensitivities: that
    of the trace at C, also when the residual is the mean over the cycle-to-cycle
    nodes (they differ by O(sigma^2); a Gauss-Newton step needs no more, and one
    sensitivity run instead of one per node saves most of the time)."""
    t0 = time.perf_counter()
    cc = closed_cycle(spec)
    w = 1.0 / (1e5 * math.sqrt(len(p_meas)))
    if jac:
        return {"J": cc.trace_and_jacobian(C)[1] * w, "time": time.perf_counter() - t0}
    return {"r": (cc.mean_trace(C, sigma) - p_meas) * w, "time": time.perf_counter() - t0}


def task_peg(spec: ClosedCycleSpec, p_meas_pre: np.ndarray, iterations: int = 2
             ) -> float:
    """The pressure at IVC that matches the model's compression (IVC to the spark,
    which no multiplier changes) to the measured one in the least-squares sense: the
    compression trace scales with p_IVC at a given trapped mass, so each iteration
    multiplies p_IVC by sum(p_meas p_model) / sum(p_model^2) (thermodynamic pegging)."""
    from dataclasses import replace
    sp = spec
    for _ in range(iterations):
        pre = closed_cycle(sp).p_pre
        sp = replace(sp, p_ivc=sp.p_ivc * float(pre @ p_meas_pre) / float(pre @ pre))
    return sp.p_ivc


def task_ccv_gradient(spec: ClosedCycleSpec, C: np.ndarray, theta: np.ndarray,
                      p_mean: np.ndarray, geom: Any, h: float = 0.02) -> np.ndarray:
    """d(PcylMax [bar], MFB50 [deg]) / d(ln C_j) for the cycle-to-cycle varied
    multipliers, by central differences of the analysed model cycle."""
    cc = closed_cycle(spec)
    g = np.zeros((2, len(CCV_VARIED)))
    for col, j in enumerate(CCV_VARIED):
        vals = []
        for sgn in (1, -1):
            Cj = np.array(C, dtype=float)
            Cj[j] *= math.exp(sgn * h)
            a = analyze_cycle(theta, splice(theta, p_mean, *cc.full(Cj)), geom)
            vals.append([a["PcylMax"] / 1e5, a["MFB50"]])
        g[:, col] = (np.array(vals[0]) - np.array(vals[1])) / (2 * h)
    return g


def task_full(spec: ClosedCycleSpec, C: np.ndarray, sigma: float = 0.0
              ) -> tuple[np.ndarray, np.ndarray]:
    return closed_cycle(spec).full(C, sigma)


# -- the fit ---------------------------------------------------------------------------

class Problem:
    """The data set as the fit sees it: per point the closed-cycle spec and the mean
    measured pressure at the model's samples from the spark to EVO."""

    def __init__(self, data: PressureData, w: Workers | None = None, peg: bool = True):
        from dataclasses import replace
        self.data = data
        self.specs = data.specs()
        #: p_IVC from the trace around IVC, and after pegging to the compression
        self.p_ivc = {sp.name: {"trace": sp.p_ivc} for sp in self.specs}
        if peg and w is not None:
            args = [(sp, pt.p_at(np.degrees(sp.angles()[0])))
                    for sp, pt in zip(self.specs, data.points)]
            pegged = w.map(task_peg, args)
            self.specs = [replace(sp, p_ivc=p) for sp, p in zip(self.specs, pegged)]
            for sp in self.specs:
                self.p_ivc[sp.name]["pegged"] = sp.p_ivc
        self.meas = []
        for pt, sp in zip(data.points, self.specs):
            _, post = sp.angles()
            self.meas.append(pt.p_at(np.degrees(post)))
        self.lo = np.array([BOUNDS[m][0] for m in MULTIPLIERS])
        self.hi = np.array([BOUNDS[m][1] for m in MULTIPLIERS])
        #: cycle-to-cycle spread of the combustion the model of the mean cycle includes
        self.sigma = 0.0
        # the measured cycle-to-cycle variances of PcylMax [bar^2] and MFB50 [deg^2];
        # the sensor noise (Pa): the spread over the cycles on the compression (from
        # IVC + 10 deg to the spark - 10 deg), which has no cycle-to-cycle variation
        self.var = []
        self.noise = []
        self.cycles = [len(pt.cycles) for pt in data.points]
        for pt, sp in zip(data.points, self.specs):
            lo, hi = math.degrees(sp.ivc) + 10.0, -math.degrees(sp.spark) - 10.0
            sel = (pt.theta >= lo) & (pt.theta <= hi)
            self.noise.append(float(np.sqrt(np.mean(np.var(pt.cycles[:, sel], axis=0,
                                                           ddof=1))))
                              if len(pt.cycles) > 1 and sel.any() else 1e3)
            a = [analyze_cycle(pt.theta, c, data.geometry) for c in pt.cycles]
            P = np.array([x["PcylMax"] / 1e5 for x in a])
            M = np.array([x["MFB50"] for x in a])
            self.var.append([float(np.var(P, ddof=1)) if len(P) > 1 else 0.0,
                             float(np.nanvar(M, ddof=1)) if len(M) > 1 else 0.0])

    def estimate_ccv(self, C: np.ndarray, w: Workers) -> float:
        """sigma of the cycle-to-cycle variation (`closed_cycle.ccv_nodes`) from the
        measured spread: to first order var(y) = sigma^2 sum_j (dy/d ln C_j)^2 for
        y = PcylMax and MFB50 at every point; sigma^2 by least squares over all of them,
        each metric scaled by its typical spread."""
        g = w.map(task_ccv_gradient, [(sp, C, pt.theta, pt.mean, self.data.geometry)
                                      for sp, pt in zip(self.specs, self.data.points)])
        V = np.array(self.var)                          # (points, 2)
        G = np.array([np.sum(gk ** 2, axis=1) for gk in g])   # (points, 2)
        scale = np.sqrt(np.mean(V, axis=0)) + 1e-12
        Vn, Gn = V / scale ** 2, G / scale ** 2
        ok = np.isfinite(Vn) & np.isfinite(Gn)
        s2 = float(np.sum(Vn[ok] * Gn[ok]) / max(np.sum(Gn[ok] ** 2), 1e-300))
        return math.sqrt(max(s2, 0.0))


def grid_search(prob: Problem, w: Workers, n: int = 5, levels: int = 4,
                log: Any = print, center: np.ndarray | None = None,
                half: np.ndarray | None = None) -> dict[str, Any]:
    """The paper's grid search, refined `levels - 1` times around the best point
    (over the whole ranges, or +-half around center)."""
    t0 = time.perf_counter()
    center = (prob.lo + prob.hi) / 2 if center is None else np.asarray(center)
    half = (prob.hi - prob.lo) / 2 if half is None else np.asarray(half)
    runs = 0
    best_C, best_f = center, math.inf
    history = []
    chunks = max(1, math.ceil(2 * w.jobs / len(prob.specs)))
    for level in range(levels):
        axes = [np.linspace(max(lo, c - h), min(hi, c + h), n)
                for lo, hi, c, h in zip(prob.lo, prob.hi, center, half)]
        combos = np.array(list(itertools.product(*axes)))
        parts = np.array_split(np.arange(len(combos)), chunks)
        args = [(sp, pm, combos[ix], prob.sigma) for sp, pm in zip(prob.specs, prob.meas)
                for ix in parts]
        out = w.map(task_sse, args)
        sse = np.zeros(len(combos))
        k = 0
        for _ in prob.specs:
            for ix in parts:
                sse[ix] += out[k]["sse"]
                runs += out[k]["runs"]
                k += 1
        i = int(np.argmin(sse))
        if sse[i] < best_f:
            best_f, best_C = float(sse[i]), combos[i]
        step = np.array([a[1] - a[0] for a in axes])
        center, half = best_C, step
        history.append({"level": level + 1, "combinations": len(combos),
                        "best": dict(zip(MULTIPLIERS, map(float, best_C))),
                        "objective": best_f, "step": dict(zip(MULTIPLIERS, map(float, step)))})
        log(f"  grid level {level + 1}/{levels}: {len(combos)} combinations x "
            f"{len(prob.specs)} points, best {_fmt_C(best_C)}, "
            f"objective {best_f:.3e} bar^2")
    return {"multipliers": dict(zip(MULTIPLIERS, map(float, best_C))),
            "objective": best_f, "model_runs": runs, "sensitivity_runs": 0,
            "wall_time": time.perf_counter() - t0, "history": history,
            "final_step": (half / 1.0).tolist()}


def lsq_fit(prob: Problem, w: Workers, start: np.ndarray | None = None,
            log: Any = print) -> dict[str, Any]:
    """Gradient-based least squares with the Jacobian from forward sensitivities.

    With cycle-to-cycle variation (sigma > 0) the mean of a point's N cycles is that of
    cycles whose varied multipliers (C_TFS, C_FKG) scatter around the engine's: their
    sample mean is off by about sigma/sqrt(N). Each point k therefore gets two random
    effects (u_k, v_k): its cycles' mean is modelled with C_FKG e^u_k, C_TFS e^v_k, and
    the fit adds the penalty rows u_k, v_k / (sigma/sqrt(N)) in units of the trace
    residual's noise (the sensor noise / sqrt(N), measured on the compression, which
    does not vary from cycle to cycle). Without them, these per-point offsets would be
    explained by the weakly determined multipliers (C_FKG, C_TLS), a bias of several %."""
    from scipy.optimize import least_squares
    t0 = time.perf_counter()
    counts = {"runs": 0, "sens": 0}
    nC = len(MULTIPLIERS)
    K = len(prob.specs)
    C0 = np.ones(nC) if start is None else np.asarray(start, dtype=float)
    C0 = np.clip(C0, prob.lo, prob.hi)
    nodes = len(ccv_nodes(prob.sigma)[1])
    rand = prob.sigma > 0
    nv = len(CCV_VARIED)
    # penalty weight of a random effect, in the units of the trace residual
    lam = np.array([prob.noise[k] / math.sqrt(prob.cycles[k]) /
                    (prob.sigma / math.sqrt(prob.cycles[k]) if rand else 1.0) / 1e5
                    / math.sqrt(len(prob.meas[k])) for k in range(K)])

    def split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        C = x[:nC]
        U = x[nC:].reshape(K, nv) if rand else np.zeros((K, nv))
        return C, U

    def point_C(C: np.ndarray, U: np.ndarray, k: int) -> np.ndarray:
        Ck = C.copy()
        for i, j in enumerate(CCV_VARIED):
            Ck[j] *= math.exp(U[k, i])
        return Ck

    def fun(x: np.ndarray) -> np.ndarray:
        C, U = split(x)
        out = w.map(task_residual, [(sp, pm, point_C(C, U, k), False, prob.sigma)
                                    for k, (sp, pm) in enumerate(zip(prob.specs,
                                                                     prob.meas))])
        counts["runs"] += len(out) * nodes
        r = np.concatenate([o["r"] for o in out] + ([(U * lam[:, None]).ravel()]
                                                     if rand else []))
        return np.where(np.isfinite(r), r, 1e3)

    def jac(x: np.ndarray) -> np.ndarray:
        C, U = split(x)
        out = w.map(task_residual, [(sp, pm, point_C(C, U, k), True, prob.sigma)
                                    for k, (sp, pm) in enumerate(zip(prob.specs,
                                                                     prob.meas))])
        counts["sens"] += len(out)                 # one sensitivity run per point
        rows = []
        for k, o in enumerate(out):
            Ck = point_C(C, U, k)
            Jk = o["J"]                            # d r_k / d C_k
            block = np.zeros((Jk.shape[0], len(x)))
            block[:, :nC] = Jk * (Ck / C)[None, :]
            if rand:
                for i, j in enumerate(CCV_VARIED):
                    block[:, nC + k * nv + i] = Jk[:, j] * Ck[j]
            rows.append(block)
        if rand:
            pen = np.zeros((K * nv, len(x)))
            for k in range(K):
                for i in range(nv):
                    pen[k * nv + i, nC + k * nv + i] = lam[k]
            rows.append(pen)
        J = np.vstack(rows)
        return np.where(np.isfinite(J), J, 0.0)

    x0 = np.concatenate([C0, np.zeros(K * nv if rand else 0)])
    bu = 10 * prob.sigma if rand else 0.0
    lo = np.concatenate([prob.lo, np.full(len(x0) - nC, -bu)])
    hi = np.concatenate([prob.hi, np.full(len(x0) - nC, bu)])
    sol = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf",
                        x_scale="jac", ftol=1e-12, xtol=1e-10, gtol=1e-12, max_nfev=60)
    C, U = split(sol.x)
    n = sum(len(m) for m in prob.meas)
    # standard errors from the Jacobian at the optimum (Gauss-Newton covariance, the
    # residual variance from the fit): a lower bound where residuals are correlated
    try:
        s2 = 2 * sol.cost / max(n - nC, 1)
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        se = np.sqrt(np.diag(cov))[:nC]
        cond = float(np.linalg.cond(sol.jac[:n, :nC]))
    except np.linalg.LinAlgError:
        se, cond = np.full(nC, np.nan), math.inf
    trace_obj = float(np.sum(sol.fun[:n] ** 2))
    log(f"  least squares: {sol.nfev} evaluations, {sol.njev} Jacobians, "
        f"{_fmt_C(C)}, objective {trace_obj:.3e} bar^2 ({sol.message})")
    res = {"multipliers": dict(zip(MULTIPLIERS, map(float, C))),
           "objective": trace_obj, "model_runs": counts["runs"],
           "sensitivity_runs": counts["sens"], "iterations": int(sol.nfev),
           "jacobians": int(sol.njev), "wall_time": time.perf_counter() - t0,
           "standard_error": dict(zip(MULTIPLIERS, map(float, se))),
           "jacobian_condition": cond, "status": str(sol.message),
           "start": dict(zip(MULTIPLIERS, map(float, C0)))}
    if rand:
        res["point_effects"] = {sp.name: {MULTIPLIERS[j]: float(U[k, i])
                                          for i, j in enumerate(CCV_VARIED)}
                                for k, sp in enumerate(prob.specs)}
    return res


def _fit(prob: Problem, w: Workers, meth: str, ccv: float | str, grid_n: int,
         grid_levels: int, log: Any) -> dict[str, Any]:
    """One method, with sigma estimated at the start and again at the fit until it
    changes by less than 2 % (each new sigma refits from the last result). Least
    squares starts with the plain mean-cycle fit (sigma 0: one run per point and
    evaluation), whose result is near enough to estimate sigma well."""
    C = np.ones(len(MULTIPLIERS))
    auto = ccv == "auto"
    total = {"model_runs": 0, "sensitivity_runs": 0, "wall_time": 0.0}
    if auto and meth == "lsq":
        prob.sigma = 0.0
        log(f"  {meth}: the plain mean cycle first (sigma 0)")
        r0 = lsq_fit(prob, w, start=C, log=log)
        for k in total:
            total[k] += r0[k]
        C = np.array([r0["multipliers"][m] for m in MULTIPLIERS])
    prob.sigma = prob.estimate_ccv(C, w) if auto else float(ccv)
    sigmas = [prob.sigma]
    r: dict[str, Any] = {}
    for rnd in range(4):
        log(f"  {meth}: cycle-to-cycle sigma {prob.sigma:.4f}"
            + (" (estimated from the spread of PcylMax and MFB50)" if auto else ""))
        if meth == "grid":
            r = (grid_search(prob, w, grid_n, grid_levels, log) if rnd == 0 else
                 grid_search(prob, w, grid_n, 1, log, center=C,
                             half=np.array(r["final_step"])))
        else:
            r = lsq_fit(prob, w, start=C, log=log)
        for k in total:
            total[k] += r[k]
        C = np.array([r["multipliers"][m] for m in MULTIPLIERS])
        if not auto:
            break
        s_new = prob.estimate_ccv(C, w)
        if abs(s_new - prob.sigma) <= 0.02 * max(prob.sigma, 1e-6):
            break
        prob.sigma = s_new
        sigmas.append(s_new)
    r.update(total)
    r["ccv_sigma"] = prob.sigma
    r["ccv_sigma_rounds"] = sigmas
    return r


def _fmt_C(C: Any) -> str:
    return ", ".join(f"{m} {float(c):.4f}" for m, c in zip(MULTIPLIERS, C))


# -- the report (Tables 3-5) -----------------------------------------------------------
