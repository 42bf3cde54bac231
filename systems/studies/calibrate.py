"""Calibration of the flame multipliers C_DE, C_FKG, C_TFS, C_TLS against measured
cylinder pressure (`cdasys calibrate DATA`).

The model of each operating point is its closed cycle (`closed_cycle.py`: the engine's
Cylinder from the measured state at IVC to EVO). The fit compares the ensemble-averaged
measured pressure with the model from the spark to EVO (0.5 deg samples), every point
with the same weight::

    r_k(C) = (p_model,k(C) - p_meas,k) / (1 bar) / sqrt(n_k),   minimise sum_k |r_k|^2

Two methods:

- `grid`: the paper's grid search. A full-factorial grid of n values per multiplier
  over its range, then `levels - 1` refinements, each a grid of n values over +-1 step
  of the previous grid around its best point (the step halves with n = 5).
- `lsq`: a gradient-based least-squares fit (trust-region reflective, scipy
  `least_squares`, within the same ranges) whose Jacobian comes from CasADi/CVODES
  forward sensitivities of the pressure trace with respect to the multipliers.

Both are parallel over operating points (local processes or a Dask cluster). The report
has the form of the paper's Tables 3-5: R^2 and RMSE over the points of each mode of
PcylMax, its angle, MFB50, burn duration (MFB10-90) and IMEP, measured against model,
each computed by the same combustion analysis (`analysis.analyze_cycle`) of the measured
mean cycle and of that cycle with its closed part replaced by the model's. The fit
itself (the objective, the grid search, the least-squares fit): `fit.py`.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components.engine.analysis import analyze_cycle

from .closed_cycle import (
    MULTIPLIERS,
    splice,
)
from .fit import Problem, _fit, task_full
from .parallel import Workers
from .pressure_data import PressureData, PressurePoint

METRICS = [("PcylMax", "bar", 1e-5), ("CA_PcylMax", "deg", 1.0), ("MFB50", "deg", 1.0),
           ("burn_duration", "deg", 1.0), ("IMEP_net", "bar", 1e-5)]
MODE_NAMES = {4: "normal", 2: "CDA"}


def point_metrics(pt: PressurePoint, th_model: np.ndarray, p_model: np.ndarray,
                  geom: Any) -> dict[str, dict[str, float]]:
    """The indices of the measured mean cycle and of the model's (the measured cycle
    with its closed part replaced by the model's)."""
    theta, p = pt.theta, pt.mean
    return {"measured": analyze_cycle(theta, p, geom),
            "model": analyze_cycle(theta, splice(theta, p, th_model, p_model), geom)}


def accuracy_table(data: PressureData, per_point: list[dict[str, Any]]
                   ) -> dict[str, dict[str, dict[str, float]]]:
    """R^2 and RMSE of each metric over the points of each mode."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    modes = sorted({pt.mode for pt in data.points}, reverse=True)
    for mode in modes:
        rows = [pp for pt, pp in zip(data.points, per_point) if pt.mode == mode]
        tab = {}
        for k, unit, f in METRICS:
            y = np.array([r["measured"][k] for r in rows]) * f
            yh = np.array([r["model"][k] for r in rows]) * f
            ok = np.isfinite(y) & np.isfinite(yh)
            y, yh = y[ok], yh[ok]
            rmse = float(np.sqrt(np.mean((yh - y) ** 2))) if len(y) else math.nan
            sst = float(np.sum((y - y.mean()) ** 2)) if len(y) > 1 else 0.0
            r2 = 1.0 - float(np.sum((yh - y) ** 2)) / sst if sst > 0 else math.nan
            tab[k] = {"R2": r2, "RMSE": rmse, "unit": unit, "points": int(len(y))}
        out[MODE_NAMES.get(mode, f"{mode} cylinders")] = tab
    return out


def calibrate(data: PressureData, out: Path, method: str = "both", jobs: int = 1,
              scheduler: str | None = None, grid_n: int = 5, grid_levels: int = 4,
              plots: bool = True, peg: bool = True, ccv: float | str = "auto",
              log: Any = print) -> dict[str, Any]:
    """Fit the multipliers by `method` (lsq, grid or both) and write the report to
    `out`: calibration.json, accuracy.csv and the plots. `ccv`: the cycle-to-cycle
    spread sigma the model of the mean cycle includes ("auto": estimated from the
    data; 0: the plain mean-cycle fit). Returns the report."""
    out.mkdir(parents=True, exist_ok=True)
    methods = ["grid", "lsq"] if method == "both" else [method]
    report: dict[str, Any] = {"data": str(data.path), "points": [p.name for p in
                                                                  data.points],
                              "truth": data.truth, "methods": {}}
    t0 = time.perf_counter()
    with Workers(jobs, scheduler) as w:
        report["workers"] = w.where
        prob = Problem(data, w, peg=peg)
        report["p_ivc"] = prob.p_ivc
        log(f"  {len(prob.specs)} operating points, {sum(len(m) for m in prob.meas)} "
            f"pressure samples, on {w.where}")
        for meth in methods:
            r = _fit(prob, w, meth, ccv, grid_n, grid_levels, log)
            C = np.array([r["multipliers"][m] for m in MULTIPLIERS])
            fulls = w.map(task_full, [(sp, C, prob.sigma) for sp in prob.specs])
            per_point = [point_metrics(pt, th, p, data.geometry)
                         for pt, (th, p) in zip(data.points, fulls)]
            r["accuracy"] = accuracy_table(data, per_point)
            r["per_point"] = {pt.name: {k: {"measured": pp["measured"][k] * f,
                                            "model": pp["model"][k] * f, "unit": u}
                                        for k, u, f in METRICS}
                              for pt, pp in zip(data.points, per_point)}
            if data.truth:
                r["error_vs_truth"] = {m: r["multipliers"][m] / data.truth[m] - 1.0
                                       for m in MULTIPLIERS}
            r["_traces"] = fulls
            report["methods"][meth] = r
    report["wall_time"] = time.perf_counter() - t0
    files = write_report(data, report, out, plots)
    report["files"] = files
    return report


def write_report(data: PressureData, report: dict[str, Any], out: Path, plots: bool
                 ) -> list[str]:
    files = []
    traces = {m: r.pop("_traces") for m, r in report["methods"].items()}
    (out / "calibration.json").write_text(json.dumps(report, indent=1, default=_json) + "\n")
    files.append("calibration.json")
    with open(out / "accuracy.csv", "w") as f:
        f.write("method,mode,metric,unit,R2,RMSE,points\n")
        for meth, r in report["methods"].items():
            for mode, tab in r["accuracy"].items():
                for k, v in tab.items():
                    f.write(f"{meth},{mode},{k},{v['unit']},{v['R2']:.6g},{v['RMSE']:.6g},"
                            f"{v['points']}\n")
    files.append("accuracy.csv")
    if plots:
        files += plot_traces(data, traces, out)
    return files


def _json(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return str(x)


def plot_traces(data: PressureData, traces: dict[str, list], out: Path) -> list[str]:
    from cdasys.solver.plots import new_figure, save
    n = len(data.points)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    # outside pyplot: the user's matplotlib backend is never touched
    fig, axs = new_figure((4.6 * cols, 3.4 * rows), rows, cols, squeeze=False)
    styles = {"grid": ("tab:orange", "--"), "lsq": ("tab:blue", "-")}
    for k, pt in enumerate(data.points):
        ax = axs[k // cols][k % cols]
        sel = (pt.theta >= -60) & (pt.theta <= 100)
        ax.plot(pt.theta[sel], pt.cycles[:, sel].T / 1e5, color="0.85", lw=0.5)
        ax.plot(pt.theta[sel], pt.mean[sel] / 1e5, color="k", lw=1.6, label="measured mean")
        for meth, fl in traces.items():
            th, p = fl[k]
            s = (th >= -60) & (th <= 100)
            c, ls = styles.get(meth, ("tab:green", ":"))
            ax.plot(th[s], p[s] / 1e5, color=c, ls=ls, lw=1.2, label=f"model ({meth})")
        ax.set_title(f"{pt.name} ({MODE_NAMES.get(pt.mode, pt.mode)})", fontsize=9)
        ax.set_xlabel("crank angle [deg ATDC]")
        ax.set_ylabel("cylinder pressure [bar]")
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7)
    for k in range(n, rows * cols):
        axs[k // cols][k % cols].axis("off")
    fig.suptitle("Measured cycles (grey), their mean and the calibrated model")
    save(fig, out / "traces.png", layout="tight")
    return ["traces.png"]


def report_text(report: dict[str, Any]) -> str:
    lines = []
    truth = report.get("truth")
    head = f"  {'':14s}" + "".join(f"{m:>9s}" for m in MULTIPLIERS) + \
        f"{'runs':>9s}{'sens.':>7s}{'time':>8s}"
    lines.append(head)
    if truth:
        lines.append(f"  {'truth':14s}" + "".join(f"{truth[m]:9.4f}" for m in MULTIPLIERS))
    for meth, r in report["methods"].items():
        C = r["multipliers"]
        lines.append(f"  {meth:14s}" + "".join(f"{C[m]:9.4f}" for m in MULTIPLIERS)
                     + f"{r['model_runs']:9d}{r['sensitivity_runs']:7d}"
                     f"{r['wall_time']:7.1f}s")
        if truth:
            e = r["error_vs_truth"]
            lines.append(f"  {'  error':14s}" + "".join(f"{100 * e[m]:8.2f}%"
                                                        for m in MULTIPLIERS))
    for meth, r in report["methods"].items():
        lines.append(f"\n  accuracy ({meth}): R^2 / RMSE")
        for mode, tab in r["accuracy"].items():
            cells = "  ".join(f"{k} {v['R2']:.3f} / {v['RMSE']:.3g} {v['unit']}"
                              for k, v in tab.items())
            lines.append(f"    {mode}: {cells}")
    return "\n".join(lines)
