"""Wall time per call of the limit-aware MHSG controller's QP, before (IPOPT on the
(u, y) formulation, as `MHSGController.limit_aware` had it) and after (`LimitAwareQP`:
banded PDAS warm-started from the last cycle, interior point for a cold start), in one
run on this machine, the two interleaved call by call so that both see the same load.

    python benchmarks/bench_mhsg_qp.py [--cycles 40] [--json FILE]
    python benchmarks/bench_mhsg_qp.py --model models/cda.yaml --cycles 20   # recorded

Input: a sequence of engine cycles per operating point. By default synthetic (fast): the
slider-crank torque of the CDA engine (two cylinders firing with a Wiebe burn, two gas
springs) whose loop pressure settles from 0.57 to 0.74 bar over the first ten cycles and
whose burn varies +-3 % from cycle to cycle (so that the warm start has work to do in
every cycle, more than in a converged deterministic run), at 1000 and 3000 rpm with the
paper's limits (100 N m, 10 kW); the period varies by 1e-8 from cycle to cycle, as in a
run. With --model the torque estimates and limits the
controller sees in a run of that netlist (the limit-aware controller, `--cycles` cycles,
at --speed; minutes). Each call is the whole `limit_aware` of the block (2 deg block
means, QP, interpolation to 0.5 deg).

Prints per point the median / 90th percentile / maximum wall time per call of each, the
CPU time, the iterations of the new solver, and the largest relative difference of the
objective (new minus IPOPT, evaluated the same way: negative means the new one is lower).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import time
from datetime import date
from typing import Any

import numpy as np

from cdasys.components.mhsg.controller import MHSGController, slider_crank_torque
from cdasys.components.mhsg.limit_aware import limit_aware_objective

RATIO = 2.67


def crank_torque(p_loop: float, burn: np.ndarray, N: int = 1440) -> np.ndarray:
    """The synthetic engine torque of the CDA four-cylinder over one cycle (firing TDCs
    at 0, 180, 360, 540 deg; the cylinders at 0 and 360 deg deactivated)."""
    B, S, l, cr = 0.072, 0.097, 0.1522, 10.0
    r, A = S / 2, math.pi * B * B / 4
    Vd = A * S
    Vc = Vd / (cr - 1)
    theta = np.arange(N) * 4 * math.pi / N
    T = np.full(N, -8.0)
    for i in range(4):
        ph = (theta - i * math.pi + 2 * math.pi) % (4 * math.pi) - 2 * math.pi
        V = Vc + A * (r * (1 - np.cos(ph)) + l - np.sqrt(l * l - (r * np.sin(ph)) ** 2))
        Vb = Vc + Vd
        if i in (0, 2):
            p = p_loop * (Vb / V) ** 1.3
        else:
            d = np.degrees(ph)
            xb = np.where(d > -10, 1 - np.exp(-5 * np.clip((d + 10) / 45, 0, None) ** 3), 0)
            p = np.where(np.abs(ph) < math.pi,
                         0.5e5 * (Vb / V) ** 1.33 * (1 + 6.0 * burn[i] * xb),
                         np.where(ph >= math.pi, 1.05e5, 0.5e5))
        T += slider_crank_torque(p, ph, B, S, l, 1e5)
    return T


def synthetic_cycles(rpm: float, cycles: int, seed: int = 1) -> list[dict[str, Any]]:
    rng = np.random.default_rng(seed)
    w = rpm * 2 * math.pi / 60
    period = 4 * math.pi / w
    ctrl = MHSGController("c", {"period": 4 * math.pi, "period_unit": "rad"})
    th = np.arange(1440) * 4 * math.pi / 1440
    out = []
    for j in range(cycles):
        p_loop = 0.57e5 + 0.17e5 * (1 - math.exp(-j / 3))
        T = crank_torque(p_loop, 1 + 0.03 * rng.standard_normal(4))
        wg = w * (1 + 0.01 * np.sin(2 * th + 0.1 * j))
        # the cycle period varies by ~1e-8 from cycle to cycle as in a run (where the old
        # code, keyed on the lag factor to 12 digits, rebuilt its IPOPT solver each cycle)
        out.append({"T": T, "L": ctrl.limits(wg),
                    "period": period * (1 + 2e-8 * rng.standard_normal())})
    return out


def recorded_cycles(model: str, rpm: float, cycles: int) -> list[dict[str, Any]]:
    """The (T_eng, L, period) of every limit-aware call in a run of `model`."""
    import cdasys
    calls: list[dict[str, Any]] = []
    orig = MHSGController.limit_aware

    def spy(self: MHSGController, T: np.ndarray, L: np.ndarray, period: float
            ) -> np.ndarray:
        calls.append({"T": np.array(T), "L": np.array(L), "period": float(period)})
        return orig(self, T, L, period)

    MHSGController.limit_aware = spy  # type: ignore[method-assign]
    try:
        m = cdasys.load(model, {"mhsg_ctrl.method": "limit_aware", "speed": f"{rpm} rpm",
                                "experiment.cycles": cycles})
        m.simulate(progress=False)
    finally:
        MHSGController.limit_aware = orig  # type: ignore[method-assign]
    return calls


class IpoptBefore:
    """The limit-aware QP as it was (CasADi + IPOPT, tol 1e-9; u and y as variables, the
    lag as 360 equalities, bounds on u; the solver built again whenever the lag factor
    changes in its 12th digit, which in a run is every cycle)."""

    def __init__(self, ratio: float = RATIO, tau: float = 3e-3, weight: float = 1e-4):
        self.ratio, self.tau, self.weight = ratio, tau, weight
        self.key: tuple[int, float] | None = None

    def __call__(self, T_eng: np.ndarray, L: np.ndarray, period: float) -> np.ndarray:
        import casadi as ca
        m = 4
        Tc = T_eng.reshape(-1, m).mean(axis=1)
        Lc = L.reshape(-1, m).min(axis=1)
        nc = len(Tc)
        k = nc // 4
        r = self.ratio
        a = math.exp(-period / nc / self.tau)
        key = (nc, round(a, 12))
        if self.key != key:
            u = ca.SX.sym("u", nc)
            y = ca.SX.sym("y", nc)
            Tp = ca.SX.sym("T", nc)
            tot = Tp + r * y
            shift = ca.vertcat(tot[nc - k:], tot[:nc - k])
            J = ca.sumsqr(tot - shift) + self.weight * ca.sumsqr(r * y)
            g = ca.vertcat(y[1:], y[0]) - (a * y + (1 - a) * u)
            self.qp = ca.nlpsol("mhsg_qp", "ipopt",
                                {"x": ca.vertcat(u, y), "p": Tp, "f": J, "g": g},
                                {"ipopt.print_level": 0, "print_time": False,
                                 "ipopt.sb": "yes", "ipopt.tol": 1e-9})
            self.key = key
        y0 = np.clip(0.5 * (np.roll(Tc, k) - Tc) / r, -Lc, Lc)
        big = 1e6
        sol = self.qp(x0=np.concatenate([y0, y0]), p=Tc, lbg=0, ubg=0,
                      lbx=np.concatenate([-Lc, -big * np.ones(nc)]),
                      ubx=np.concatenate([Lc, big * np.ones(nc)]))
        uc = np.array(sol["x"]).ravel()[:nc]
        self.last = (uc, Tc, a)
        grid_c = (np.arange(nc) + 0.5) * m
        return np.interp(np.arange(len(T_eng)), grid_c, uc, period=len(T_eng))


def run_point(cycles: list[dict[str, Any]]) -> dict[str, Any]:
    before = IpoptBefore()
    after = MHSGController("c", {"method": "limit_aware", "period": 4 * math.pi,
                                 "period_unit": "rad"})
    after.reset()
    cold = MHSGController("c", {"method": "limit_aware", "period": 4 * math.pi,
                                "period_unit": "rad"})
    t: dict[str, list[float]] = {"before": [], "after": [], "after_cold": []}
    cpu: dict[str, list[float]] = {"before": [], "after": []}
    its: list[dict[str, int]] = []
    methods: list[str] = []
    rel: list[float] = []
    before(cycles[0]["T"], cycles[0]["L"], cycles[0]["period"])     # build IPOPT once
    for c in cycles:
        T, L, period = c["T"], c["L"], c["period"]
        t0, c0 = time.perf_counter(), time.process_time()
        before(T, L, period)
        t["before"].append(time.perf_counter() - t0)
        cpu["before"].append(time.process_time() - c0)
        t0, c0 = time.perf_counter(), time.process_time()
        after.limit_aware(T, L, period)
        t["after"].append(time.perf_counter() - t0)
        cpu["after"].append(time.process_time() - c0)
        info = after.state["qp"]
        its.append(info["iterations"])
        methods.append(info["method"])
        cold.reset()                                   # no memory: a cold start each time
        t0 = time.perf_counter()
        cold.limit_aware(T, L, period)
        t["after_cold"].append(time.perf_counter() - t0)
        uc, Tc, a = before.last
        Lc = L.reshape(-1, 4).min(axis=1)
        J_before = limit_aware_objective(np.clip(uc, -Lc, Lc), Tc, a, RATIO, 1e-4)
        rel.append((info["objective"] - J_before) / J_before)

    def stats(x: list[float]) -> dict[str, float]:
        ms = sorted(1e3 * v for v in x)
        return {"median_ms": statistics.median(ms),
                "p90_ms": ms[min(len(ms) - 1, int(0.9 * len(ms)))], "max_ms": ms[-1]}

    return {"calls": len(cycles),
            "before_ipopt": {**stats(t["before"]),
                             "cpu_median_ms": 1e3 * statistics.median(cpu["before"])},
            "after_warm": {**stats(t["after"]),
                           "cpu_median_ms": 1e3 * statistics.median(cpu["after"])},
            "after_cold": stats(t["after_cold"]),
            "pdas_iterations": [i["pdas"] for i in its],
            "ipm_iterations": [i["ipm"] for i in its],
            "methods": {m: methods.count(m) for m in sorted(set(methods))},
            "after_warm_ms": [round(1e3 * v, 3) for v in t["after"]],
            "objective_rel_diff_max": max(rel), "objective_rel_diff_min": min(rel)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=40)
    ap.add_argument("--model", help="record the cycles from a run of this netlist")
    ap.add_argument("--speed", type=float, action="append",
                    help="rpm (repeatable; default 1000 and 3000)")
    ap.add_argument("--json", help="also write the results to this JSON file")
    a = ap.parse_args()
    speeds = a.speed or [1000.0, 3000.0]
    res: dict[str, Any] = {"date": date.today().isoformat(), "machine": platform.node(),
                           "cpu": platform.processor() or platform.machine(),
                           "input": a.model or "synthetic", "points": {}}
    print(f"limit-aware QP, wall time per call ({res['input']}, {a.cycles} cycles)")
    print(f"{'point':>10s} {'solver':>22s} {'median':>8s} {'p90':>8s} {'max':>8s} "
          f"{'cpu med':>8s}  [ms]")
    for rpm in speeds:
        cyc = recorded_cycles(a.model, rpm, a.cycles) if a.model else \
            synthetic_cycles(rpm, a.cycles)
        r = run_point(cyc)
        res["points"][f"{rpm:g} rpm"] = r
        for key, label in (("before_ipopt", "before: IPOPT"),
                           ("after_warm", "after: PDAS, warm"),
                           ("after_cold", "after: cold (IPM+PDAS)")):
            s = r[key]
            cpu = f"{s['cpu_median_ms']:8.2f}" if "cpu_median_ms" in s else f"{'':8s}"
            print(f"{rpm:7g} rpm {label:>22s} {s['median_ms']:8.2f} {s['p90_ms']:8.2f} "
                  f"{s['max_ms']:8.2f} {cpu}")
        up = r["before_ipopt"]["median_ms"] / r["after_warm"]["median_ms"]
        print(f"{'':10s} speed-up of the median {up:.0f}x; "
              f"PDAS steps per call: median {statistics.median(r['pdas_iterations']):g}, "
              f"max {max(r['pdas_iterations'])}; {r['methods']}; objective new - IPOPT, rel.: "
              f"{r['objective_rel_diff_min']:.1e} .. {r['objective_rel_diff_max']:.1e}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
