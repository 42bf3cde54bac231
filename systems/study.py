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
import logging
from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components.mhsg.indices import mhsg_power, peak_to_peak, torque_deviation
from cdasys.solver.results import Result, _jsonable
from cdasys.solver.store import atomic_path

from .model import Model, load
from .run import simulate_run, write_run

log = logging.getLogger("cdasys")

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
    n_cyl = int(ctrl.param.get("n_cyl", 4))     # TD: the shift by 720 deg / n_cyl
    out: dict[str, Any] = {"torque_deviation": torque_deviation(total, n_cyl),
                           "peak_to_peak": peak_to_peak(total),
                           "brake_torque_deviation": torque_deviation(brake, n_cyl)}
    a = np.degrees(res.angle)
    grid = np.arange(a[-1] - CYCLE, a[-1], STEP)
    t = np.interp(grid, a, res.time)
    out.update(mhsg_power(tau_m, last_cycle(res, "mhsg.w"), last_cycle(res, "mhsg.P_el"), t))
    lim = last_cycle(res, "mhsg.T_lim")
    out.update(clipping(res, float(ctrl.param["T_max"]) if "T_max" in ctrl.param else 100.0))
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


def clipping(res: Result, T_max: float) -> dict[str, float]:
    """Shares of the last cycle where the MHSG's set-point is beyond its limit (the
    machine clips it) and where its output sits at the limit, per limit: the torque
    rating, or the power rating over the speed (whichever is lower at that angle)."""
    ref = np.abs(last_cycle(res, "mhsg.tau_ref")) if "mhsg.tau_ref" in res else \
        np.abs(last_cycle(res, "mhsg_cmd.y"))
    act = np.abs(last_cycle(res, "mhsg.tau_m"))
    lim = last_cycle(res, "mhsg.T_lim")
    by_torque = lim >= T_max * (1 - 1e-9)
    tol = 1e-6 * np.maximum(lim, 1.0)
    over = ref > lim + tol
    at = act >= lim - tol
    return {"setpoint_clipped_torque_share": float(np.mean(over & by_torque)),
            "setpoint_clipped_power_share": float(np.mean(over & ~by_torque)),
            "output_at_torque_limit_share": float(np.mean(at & by_torque)),
            "output_at_power_limit_share": float(np.mean(at & ~by_torque))}


# units of summary.json as engineers write them (values converted from SI by SCALE)
UNITS = {"torque_deviation": "N*m", "peak_to_peak": "N*m", "brake_torque_deviation": "N*m",
         "mhsg_average_power": "kW", "motoring_power": "kW", "generating_power": "kW",
         "net_electric_energy": "kJ", "mhsg_peak_torque": "N*m", "estimate_rms_error": "N*m",
         "estimate_error_vs_pp": "1", "torque_deviation_reduction": "1",
         "peak_to_peak_reduction": "1", "mhsg_within_limits": "-",
         "setpoint_clipped_torque_share": "1", "setpoint_clipped_power_share": "1",
         "output_at_torque_limit_share": "1", "output_at_power_limit_share": "1"}
SCALE = {"mhsg_average_power": 1e-3, "motoring_power": 1e-3, "generating_power": 1e-3,
         "net_electric_energy": 1e-3}


def _figure(k: str, v: Any) -> dict[str, Any]:
    if isinstance(v, (bool, np.bool_)):
        return {"value": bool(v), "unit": UNITS.get(k, "-")}
    return {"value": float(v) * SCALE.get(k, 1.0), "unit": UNITS.get(k, "1")}


def operating_point(model: Model, res: Result) -> dict[str, Any]:
    """What ran: speed, BMEP (target and measured), mode and deactivated cylinders."""
    eng = res.summary.get("engine", {})
    op: dict[str, Any] = {k: eng[k] for k in ("speed", "BMEP") if k in eng}
    ecu = model.components.get("ecu")
    if ecu is not None and "BMEP_target" in ecu.param:
        op["BMEP_target"] = {"value": float(ecu.param["BMEP_target"]) / 1e5, "unit": "bar"}
    if "mode" in eng:
        op["mode"] = eng["mode"]
    if "deactivated_cylinders" in eng:
        op["deactivated_cylinders"] = eng["deactivated_cylinders"]
    return op


def run_mhsg_study(path: str | Path, out: Path, overrides: dict[str, Any] | None = None,
                   methods: list[str] | None = None, command: list[str] | None = None,
                   csv: str | None = None, mat: bool = False,
                   **settings: Any) -> dict[str, Any]:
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
        # "general+schedule": the method with the next cycle's torque from the schedule
        ov[f"{ctrl}.method"], _, pred = meth.partition("+")
        if pred:
            ov[f"{ctrl}.predict"] = pred
        m = load(path, ov)
        log.info("study: controller %s (%d of %d)", meth, methods.index(meth) + 1,
                 len(methods))
        res, err = simulate_run(m, command, **settings)
        write_run(m, res, out / meth, csv=csv, mat=mat)
        if err is not None:
            err.out = out / meth  # type: ignore[attr-defined]
            raise err
        idx = indices(m, res, ctrl)
        runs[meth] = idx
        results[meth] = res
        models[meth] = m
    base_idx = runs["none"]
    for meth, idx in runs.items():
        if meth == "none":
            continue
        idx["torque_deviation_reduction"] = 1 - idx["torque_deviation"] / \
            base_idx["torque_deviation"]
        idx["peak_to_peak_reduction"] = 1 - idx["peak_to_peak"] / base_idx["peak_to_peak"]
    summary = {
        "status": "completed",
        "provenance": {**(results["none"].summary.get("provenance") or {}),
                       "overrides": {str(k): str(v) for k, v in (overrides or {}).items()}},
        "model": str(path),
        "operating_point": operating_point(models["none"], results["none"]),
        "controllers": {m: {k: _figure(k, v) for k, v in idx.items()}
                        for m, idx in runs.items()},
        "paper (section 4.5)": {"1000 rpm, 2 bar": {"torque_deviation_reduction": 0.98,
                                                    "peak_to_peak_reduction": 0.26,
                                                    "mhsg_average_power": 3.54},
                                "3000 rpm, 2 bar": {"torque_deviation_reduction": 0.38,
                                                    "peak_to_peak_reduction": 0.10,
                                                    "mhsg_average_power": 6.9},
                                "units": {"mhsg_average_power": "kW"}},
        "definitions": "torque of the engine and MHSG = brake torque + pulley ratio x MHSG "
                       "torque on the last cycle (0.5 deg); torque deviation = RMS of "
                       "T(theta) - T(theta - 720 deg / n_cyl); peak-to-peak = max - min; MHSG "
                       "average power = mean |T_m w_m| (no credit for regeneration)",
        "runs": {m: str(out / m) for m in runs},
        "engine": {m: results[m].summary.get("engine") for m in runs},
        "timings": {m: results[m].summary.get("timings") for m in runs},
    }
    text = study_table(runs)
    from .transition import study_transitions, transitions_text
    tr = study_transitions(models["none"], results,
                           float(models["none"].components[ctrl].param["ratio"]))
    if tr is not None:
        summary["transitions"] = tr
        text += "\n" + transitions_text(tr)
    summary["table"] = text.splitlines()
    log.info("writing the study's plots and summary.json")
    files = study_plots(models, results, ctrl, out)
    summary["plots"] = files
    summary["files"] = files + ["summary.json"]
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    summary["report_text"] = text
    return summary


def _pct(x: float | None) -> str:
    return f"{100 * x:7.1f}%" if x is not None else "      -"


def study_table(runs: dict[str, dict[str, Any]]) -> str:
    """The table of the study. `clipped T/P`: share of the last cycle where the MHSG's
    set-point is beyond its torque / power limit (and clipped by the machine)."""
    head = (f"  {'controller':16s} {'TD [N*m]':>10s} {'TD red.':>8s} {'PP [N*m]':>10s} "
            f"{'PP red.':>8s} {'P_avg [kW]':>11s} {'motor/gen [kW]':>15s} "
            f"{'clipped T/P':>12s}")
    lines = [head]
    for m, i in runs.items():
        clip = f"{100 * i['setpoint_clipped_torque_share']:4.0f}%/" \
               f"{100 * i['setpoint_clipped_power_share']:3.0f}%"
        lines.append(
            f"  {m:16s} {i['torque_deviation']:10.2f} "
            f"{_pct(i.get('torque_deviation_reduction')):>8s} "
            f"{i['peak_to_peak']:10.2f} {_pct(i.get('peak_to_peak_reduction')):>8s} "
            f"{i['mhsg_average_power'] / 1e3:11.3f} "
            f"{i['motoring_power'] / 1e3:7.2f}/{i['generating_power'] / 1e3:6.2f} "
            f"{clip:>12s}")
    lines.append("  clipped T/P: share of the last cycle with the MHSG set-point beyond its "
                 "torque / power limit")
    return "\n".join(lines)


from .study_plots import study_plots  # noqa: E402  (the plots live in their own file)
