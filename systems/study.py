"""The MHSG study of `cdasys run models/cda.yaml`: the engine run without and with each
MHSG controller, the torque indices of the paper on the converged cycle, their reduction
rates, a table, summary.json and the plots a reader of the paper expects.

A netlist asks for it with::

    study:
      type: mhsg
      controller: mhsg_ctrl            # the MHSGController block
      methods: [none, paper, limit_aware]
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components.mhsg.indices import mhsg_power, peak_to_peak, torque_deviation
from cdasys.solver.results import Result, _jsonable

from .model import Model, load
from .run import write_run

CYCLE = 720.0
STEP = 0.5


def last_cycle(res: Result, name: str) -> np.ndarray:
    """A signal over the last complete cycle on the uniform 0.5 deg grid."""
    a = np.degrees(res.angle)
    grid = np.arange(a[-1] - CYCLE, a[-1], STEP)
    return np.interp(grid, a, res[name])


def indices(model: Model, res: Result, ctrl_name: str) -> dict[str, Any]:
    ctrl = model.components[ctrl_name]
    ratio = float(ctrl.param["ratio"])
    brake = last_cycle(res, "brake.tau")
    tau_m = last_cycle(res, "mhsg.tau_m")
    total = brake + ratio * tau_m
    out: dict[str, Any] = {"torque_deviation": torque_deviation(total),
                           "peak_to_peak": peak_to_peak(total),
                           "brake_torque_deviation": torque_deviation(brake)}
    a = np.degrees(res.angle)
    grid = np.arange(a[-1] - CYCLE, a[-1], STEP)
    t = np.interp(grid, a, res.time)
    out.update(mhsg_power(tau_m, last_cycle(res, "mhsg.w"), last_cycle(res, "mhsg.P_el"), t))
    lim = last_cycle(res, "mhsg.T_lim")
    out["mhsg_peak_torque"] = float(np.max(np.abs(tau_m)))
    out["mhsg_within_limits"] = bool(np.all(np.abs(tau_m) <= lim * (1 + 1e-9) + 1e-9) and
                                     np.all(np.abs(tau_m * last_cycle(res, "mhsg.w"))
                                            <= ctrl.param["P_max"] * (1 + 1e-6)))
    est = ctrl.state.get("estimate") if hasattr(ctrl, "state") else None
    if est is not None:
        # the estimate of the last sample is of the last cycle: against the sensor
        err = est["engine"] - np.interp(est["angle"], res.angle, res["brake.tau"])
        out["estimate_rms_error"] = float(np.sqrt(np.mean(err ** 2)))
        out["estimate_error_vs_pp"] = out["estimate_rms_error"] / peak_to_peak(brake)
    return out


UNITS = {"torque_deviation": "N*m", "peak_to_peak": "N*m", "brake_torque_deviation": "N*m",
         "mhsg_average_power": "W", "motoring_power": "W", "generating_power": "W",
         "net_electric_energy": "J", "mhsg_peak_torque": "N*m", "estimate_rms_error": "N*m",
         "estimate_error_vs_pp": "1", "torque_deviation_reduction": "1",
         "peak_to_peak_reduction": "1", "mhsg_within_limits": "-"}


def run_mhsg_study(path: str | Path, out: Path, overrides: dict[str, Any] | None = None,
                   methods: list[str] | None = None, **settings: Any) -> dict[str, Any]:
    """Run the model once per controller method (`methods`, default: the netlist's
    study: section), write a run folder per method under `out`, the table, summary.json
    and the plots. Returns the summary."""
    base = load(path, overrides)
    spec = base.doc.get("study") or {}
    ctrl = str(spec.get("controller", "mhsg_ctrl"))
    methods = list(methods or spec.get("methods", ["none", "paper", "limit_aware"]))
    if "none" not in methods:
        methods.insert(0, "none")
    runs: dict[str, Any] = {}
    results: dict[str, Result] = {}
    models: dict[str, Model] = {}
    for meth in methods:
        ov = dict(overrides or {})
        ov[f"{ctrl}.method"] = meth
        m = load(path, ov)
        res = m.simulate(**settings)
        idx = indices(m, res, ctrl)
        runs[meth] = idx
        results[meth] = res
        models[meth] = m
        write_run(m, res, out / meth)
    base_idx = runs["none"]
    for meth, idx in runs.items():
        if meth == "none":
            continue
        idx["torque_deviation_reduction"] = 1 - idx["torque_deviation"] / \
            base_idx["torque_deviation"]
        idx["peak_to_peak_reduction"] = 1 - idx["peak_to_peak"] / base_idx["peak_to_peak"]
    eng = results["none"].summary.get("engine", {})
    summary = {
        "model": str(path),
        "operating point": {k: eng[k] for k in ("speed", "BMEP") if k in eng},
        "controllers": {m: {k: {"value": v, "unit": UNITS.get(k, "1")} for k, v in idx.items()}
                        for m, idx in runs.items()},
        "paper (section 4.5)": {"1000 rpm, 2 bar": {"torque_deviation_reduction": 0.98,
                                                    "peak_to_peak_reduction": 0.26,
                                                    "mhsg_average_power": 3540},
                                "3000 rpm, 2 bar": {"torque_deviation_reduction": 0.38,
                                                    "peak_to_peak_reduction": 0.10,
                                                    "mhsg_average_power": 6900}},
        "definitions": "torque of the engine and MHSG = brake torque + pulley ratio x MHSG "
                       "torque on the last cycle (0.5 deg); torque deviation = RMS of "
                       "T(theta) - T(theta - 180 deg); peak-to-peak = max - min; MHSG "
                       "average power = mean |T_m w_m| (no credit for regeneration)",
        "runs": {m: str(out / m) for m in runs},
        "engine": {m: results[m].summary.get("engine") for m in runs},
        "timings": {m: results[m].summary.get("timings") for m in runs},
    }
    text = study_table(runs)
    summary["table"] = text.splitlines()
    (out / "summary.json").write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    files = study_plots(models, results, ctrl, out)
    summary["plots"] = files
    (out / "summary.json").write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    summary["report_text"] = text
    return summary


def study_table(runs: dict[str, dict[str, Any]]) -> str:
    head = (f"  {'controller':12s} {'TD [N*m]':>10s} {'TD red.':>8s} {'PP [N*m]':>10s} "
            f"{'PP red.':>8s} {'P_avg [kW]':>11s} {'motor/gen [kW]':>15s} {'in limits':>9s}")
    lines = [head]
    for m, i in runs.items():
        tdr = i.get("torque_deviation_reduction")
        ppr = i.get("peak_to_peak_reduction")
        lines.append(
            f"  {m:12s} {i['torque_deviation']:10.2f} "
            f"{(f'{100 * tdr:7.1f}%') if tdr is not None else '      -':>8s} "
            f"{i['peak_to_peak']:10.2f} "
            f"{(f'{100 * ppr:7.1f}%') if ppr is not None else '      -':>8s} "
            f"{i['mhsg_average_power'] / 1e3:11.3f} "
            f"{i['motoring_power'] / 1e3:7.2f}/{i['generating_power'] / 1e3:6.2f} "
            f"{str(i['mhsg_within_limits']):>9s}")
    return "\n".join(lines)


def _finish(fig: Any, ax: Any, path: Path, fontsize: int, ncol: int = 1) -> str:
    """Grid, legend, layout; save and close. Returns the file name."""
    import matplotlib.pyplot as plt
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=fontsize, ncol=ncol)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path.name


def study_plots(models: dict[str, Model], results: dict[str, Result], ctrl: str,
                out: Path) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    files = []
    a_of = {m: np.arange(0.0, CYCLE, STEP) for m in results}
    th = np.arange(0.0, CYCLE, STEP)
    ratio = float(models["none"].components[ctrl].param["ratio"])
    ctrl_m = next((m for m in ("paper", "limit_aware") if m in results), None)
    # 1. cylinder pressures
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=110)
    res = results[ctrl_m or "none"]
    for i in range(1, 5):
        n = f"cyl{i}.cyl.p"
        if n in res:
            ax.plot(th, last_cycle(res, n) / 1e5, lw=1.1, label=f"cylinder {i}")
    ax.set(xlabel="crank angle in the cycle [deg] (0: firing TDC of cylinder 1)",
           ylabel="cylinder pressure [bar]", title="Cylinder pressures, last cycle", xlim=(0, 720))
    files.append(_finish(fig, ax, out / "cylinder_pressures.png", 8))
    # 2. torque components (the controller's estimate, Eqs. 9-13) against the sensor
    if ctrl_m:
        est = models[ctrl_m].components[ctrl].state.get("estimate")
        if est is not None:
            fig, ax = plt.subplots(figsize=(8, 4.5), dpi=110)
            ang = (np.degrees(est["angle"]) - np.degrees(est["angle"][0]))
            for k, lab in (("indicated", "indicated (Eq. 9)"), ("inertia", "inertia (Eq. 10)"),
                           ("friction", "friction (Eqs. 11-12)"),
                           ("engine", "engine = sum (Eq. 13)")):
                ax.plot(ang, est[k], lw=1.1, label=lab)
            ax.plot(ang, np.interp(est["angle"], res.angle, res["brake.tau"]), "k--", lw=1.0,
                    label="brake torque (sensor)")
            ax.set(xlabel="crank angle in the cycle [deg]", ylabel="torque [N*m]",
                   title=f"Torque components from the cylinder pressures ({ctrl_m})",
                   xlim=(0, 720))
            files.append(_finish(fig, ax, out / "torque_components.png", 8))
    # 3. desired against actual MHSG torque (when a controller ran)
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=110)
    for m in results:
        if m == "none":
            continue
        r = results[m]
        des = models[m].components[ctrl].state.get("desired")
        ax.plot(th, last_cycle(r, "mhsg.tau_m"), lw=1.2, label=f"actual ({m})")
        ax.plot(th, last_cycle(r, "mhsg_cmd.y"), lw=0.8, ls=":", label=f"set-point ({m})")
        if des is not None and m == "paper":
            ax.plot(th, des, lw=1.0, ls="--", label="desired, Eq. 14 (paper)")
        ax.plot(th, last_cycle(r, "mhsg.T_lim"), color="gray", lw=0.6)
        ax.plot(th, -last_cycle(r, "mhsg.T_lim"), color="gray", lw=0.6)
    ax.set(xlabel="crank angle in the cycle [deg]", ylabel="MHSG torque at its shaft [N*m]",
           title="MHSG torque: desired, set-point and actual (grey: limits)", xlim=(0, 720))
    if ctrl_m:
        files.append(_finish(fig, ax, out / "mhsg_torque.png", 7, ncol=2))
    else:
        plt.close(fig)
    # 4. brake torque with and without the MHSG
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=110)
    for m, r in results.items():
        T = last_cycle(r, "brake.tau") + ratio * last_cycle(r, "mhsg.tau_m")
        lab = "without MHSG" if m == "none" else f"with MHSG ({m})"
        ax.plot(a_of[m], T, lw=1.3 if m == "none" else 1.1, label=lab)
    ax.set(xlabel="crank angle in the cycle [deg]",
           ylabel="brake + ratio x MHSG torque [N*m]",
           title="Engine and MHSG torque over one cycle", xlim=(0, 720))
    files.append(_finish(fig, ax, out / "torque_with_without_mhsg.png", 8))
    return files
