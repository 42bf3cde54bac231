"""Indices of a run whose firing pattern changes: the mode switches of
`models/mode_switch.yaml` (all -> cda -> all) and skip-fire (`models/skip_fire.yaml`).

Per engine cycle c (the ECU's cycle: crank angle [720 c, 720 (c + 1)) deg from the
start), on the torque of the engine and MHSG, T = brake torque + pulley ratio x MHSG
torque, on the 0.5 deg grid: the mean torque M_c (over crank angle), the torque
deviation TD_c (RMS of T(theta) - T(theta - 720 deg / n_cyl) over the cycle) and the
extremes.

At a switch at cycle s, over its segment (to the next switch or the end of the run), the
final values are those of the segment's last cycle; then

- dip / bump: the largest departure of M_c from its final value (N*m, and relative), and
  the lowest and highest instantaneous torque of the segment against the final cycle's;
- settling: the cycles after the switch until M_c stays within 2 % (`MEAN_TOL`) and
  TD_c within 10 % (`TD_TOL`) of their final values for the rest of the segment
  (0: within from the switch's own cycle; None: not within by the segment's end).

Skip-fire: TD, mean torque and peak-to-peak over the last whole periods of the pattern
(RMS of the cycles' TD, mean of their means).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cdasys.components.mhsg.indices import peak_to_peak, torque_deviation
from cdasys.solver.results import Result

CYCLE = 720.0
STEP = 0.5
MEAN_TOL = 0.02
TD_TOL = 0.10


def cycle_traces(res: Result, ratio: float) -> np.ndarray:
    """The torque of the engine and MHSG of every complete cycle on the 0.5 deg grid
    (cycles x 1440)."""
    a = np.degrees(res.angle) - float(np.degrees(res.angle[0]))
    total = res["brake.tau"] + ratio * res["mhsg.tau_m"]
    n = int(np.floor(a[-1] / CYCLE + 1e-9))
    grid = np.arange(n * int(CYCLE / STEP)) * STEP
    return np.interp(grid, a, total).reshape(n, -1)


def per_cycle(traces: np.ndarray, n_cyl: int) -> dict[str, np.ndarray]:
    return {"mean": traces.mean(axis=1),
            "td": np.array([torque_deviation(t, n_cyl) for t in traces]),
            "min": traces.min(axis=1), "max": traces.max(axis=1)}


def settle(values: np.ndarray, final: float, tol: float) -> int | None:
    """Cycles from the start of `values` until they stay within tol x |final|."""
    ok = np.abs(values - final) <= tol * abs(final)
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return int(bad[-1] + 1) if bad.size else 0


def switch_indices(traces: np.ndarray, switches: list[int], n_cyl: int
                   ) -> list[dict[str, Any]]:
    """The indices of each switch (cycle numbers in `switches`)."""
    pc = per_cycle(traces, n_cyl)
    n = len(traces)
    out = []
    edges = sorted(int(s) for s in switches if 0 < s < n)
    for j, s in enumerate(edges):
        end = edges[j + 1] if j + 1 < len(edges) else n
        seg = slice(s, end)
        M, TD = pc["mean"][seg], pc["td"][seg]
        Mf, TDf = float(M[-1]), float(TD[-1])
        dev = M - Mf
        k = int(np.argmax(np.abs(dev)))
        out.append({
            "switch_cycle": s, "cycles_after": int(end - s),
            "mean_torque_before": float(pc["mean"][s - 1]), "mean_torque_final": Mf,
            "mean_torque_excursion": float(dev[k]),
            "mean_torque_excursion_relative": float(dev[k] / Mf) if Mf else None,
            "excursion_cycle": int(s + k),
            "torque_min_vs_final": float(pc["min"][seg].min() - pc["min"][end - 1]),
            "torque_max_vs_final": float(pc["max"][seg].max() - pc["max"][end - 1]),
            "td_final": TDf, "td_peak": float(TD.max()),
            "cycles_to_mean_within_2pct": settle(M, Mf, MEAN_TOL),
            "cycles_to_td_within_10pct": settle(TD, TDf, TD_TOL),
        })
    return out


def periodic_indices(traces: np.ndarray, period: int, n_cyl: int) -> dict[str, float]:
    """TD (RMS over the cycles), mean torque and peak-to-peak over the last whole
    periods of a pattern of `period` cycles (at least one, at most two)."""
    m = max(1, int(period))
    k = m * max(1, min(2, len(traces) // m - 1)) if len(traces) >= 2 * m else \
        min(m, len(traces))
    last = traces[-k:]
    td = np.array([torque_deviation(t, n_cyl) for t in last])
    return {"torque_deviation": float(np.sqrt(np.mean(td ** 2))),
            "mean_torque": float(last.mean()),
            "peak_to_peak": float(peak_to_peak(last.ravel())), "cycles": int(k)}


def study_transitions(model: Any, traces: dict[str, np.ndarray | None]
                      ) -> dict[str, Any] | None:
    """The transition (or skip-fire) indices of each method's run (its `cycle_traces`),
    or None when the engine's pattern does not change."""
    eng = getattr(model, "engine", None)
    if eng is None or not (eng.switch_cycles or eng.skip_fire):
        return None
    out: dict[str, Any] = {}
    for meth, tr in traces.items():
        if tr is None:
            continue
        if eng.switch_cycles:
            out[meth] = {"switches": switch_indices(tr, eng.switch_cycles, eng.cylinders)}
        else:
            out[meth] = {"skip_fire": periodic_indices(tr, len(eng.skip_fire),
                                                       eng.cylinders)}
    if eng.skip_fire and "none" in out:
        base = out["none"]["skip_fire"]["torque_deviation"]
        for meth, v in out.items():
            if meth != "none" and base > 0:
                v["skip_fire"]["torque_deviation_reduction"] = \
                    1 - v["skip_fire"]["torque_deviation"] / base
    return out


def transitions_text(tr: dict[str, Any]) -> str:
    lines = []
    first = next(iter(tr.values()))
    if "switches" in first:
        lines.append(f"  {'controller':18s} {'switch':>6s} {'M before':>9s} {'M final':>8s} "
                     f"{'dip/bump':>9s} {'(rel.)':>7s} {'Tmin/Tmax vs final':>19s} "
                     f"{'TD final':>8s} {'M 2%':>5s} {'TD 10%':>6s}")
        for m, v in tr.items():
            for s in v["switches"]:
                c2 = s["cycles_to_mean_within_2pct"]
                c10 = s["cycles_to_td_within_10pct"]
                rel = s["mean_torque_excursion_relative"]
                lines.append(
                    f"  {m:18s} {s['switch_cycle']:6d} {s['mean_torque_before']:9.2f} "
                    f"{s['mean_torque_final']:8.2f} {s['mean_torque_excursion']:+9.2f} "
                    f"{(100 * rel if rel is not None else float('nan')):+6.1f}% "
                    f"{s['torque_min_vs_final']:+9.1f}/{s['torque_max_vs_final']:+8.1f} "
                    f"{s['td_final']:8.2f} {'-' if c2 is None else c2:>5} "
                    f"{'-' if c10 is None else c10:>6}")
        lines.append("  per switch: mean torque M [N*m] of the cycle before and the final "
                     "cycle, the largest departure of a cycle's M from the final one, the "
                     "lowest/highest torque against the final cycle's, cycles until M within "
                     "2 % and TD within 10 % of their final values ('-': not by the end)")
    else:
        lines.append(f"  {'controller':18s} {'TD [N*m]':>9s} {'TD red.':>8s} "
                     f"{'PP [N*m]':>9s} {'mean [N*m]':>10s}")
        for m, v in tr.items():
            s = v["skip_fire"]
            red = s.get("torque_deviation_reduction")
            lines.append(f"  {m:18s} {s['torque_deviation']:9.2f} "
                         f"{(f'{100 * red:7.1f}%' if red is not None else '       -'):>8s} "
                         f"{s['peak_to_peak']:9.2f} {s['mean_torque']:10.2f}")
        lines.append(f"  skip-fire: over the last {first['skip_fire']['cycles']} cycles "
                     "(whole periods of the pattern): TD the RMS of the cycles' TD")
    return "\n".join(lines)
