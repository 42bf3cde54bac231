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
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components.mhsg.indices import mhsg_power, peak_to_peak, torque_deviation
from cdasys.solver.results import Result, _jsonable
from cdasys.solver.simulate import SimulationInterrupted
from cdasys.solver.store import atomic_path

from ..model import Model, load
from ..provenance import override_text
from ..run import simulate_run, write_run
from .study_bound import GENERATION_EFFICIENCY, bound_gaps, charged_bsfc, study_bound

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
         "output_at_torque_limit_share": "1", "output_at_power_limit_share": "1",
         "peak_to_peak_bound_reduction": "1", "target_beyond_limit_share": "1",
         "lag_torque_deviation_reduction": "1", "lag_peak_to_peak_reduction": "1",
         "lag_mhsg_average_power": "kW", "gap_to_bound": "1", "bound_gap_closed": "1",
         "BSFC": "g/kWh", "BSFC_charged": "g/kWh", "electric_power_charged": "kW"}
SCALE = {"mhsg_average_power": 1e-3, "motoring_power": 1e-3, "generating_power": 1e-3,
         "net_electric_energy": 1e-3, "lag_mhsg_average_power": 1e-3,
         "electric_power_charged": 1e-3}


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
    if "speed" not in op and "crank.w" in res and res.angle is not None:
        # a model without an engine report (the HIL class): the last cycle's mean speed
        w = float(np.mean(last_cycle(res, "crank.w")))
        op["speed"] = {"value": w * 60 / (2 * np.pi), "unit": "rpm"}
    return op


@dataclass
class ControllerRun:
    """One controller's run of the study, as the study needs it (and as a worker
    process sends it back): the indices, the run's summary, the last two cycles of the
    result (every signal; the study's plots), the controller's estimate and desired
    torque, and the error if the run failed or was interrupted."""
    method: str
    folder: str
    indices: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    result: Result | None = None
    state: dict[str, Any] = field(default_factory=dict)
    operating_point: dict[str, Any] = field(default_factory=dict)
    #: the torque of the engine and MHSG of every complete cycle, 0.5 deg (transitions)
    traces: Any = None
    error: str | None = None
    interrupted: bool = False


def last_cycles(res: Result, n: int = 2) -> Result:
    """The samples of the last `n` cycles (all signals), with the summary."""
    a = res.angle
    sel = slice(None) if a is None else \
        slice(int(np.searchsorted(a, a[-1] - n * np.radians(CYCLE) - 1e-9)), None)
    return Result(time=res.time[sel], signals={k: v[sel] for k, v in res.signals.items()},
                  units=dict(res.units), angle=None if a is None else a[sel],
                  descriptions=dict(res.descriptions), summary=dict(res.summary),
                  failed=res.failed)


#: the signals the study's indices, traces and plots read (stored whatever the netlist's
#: experiment.outputs, where the model has them)
STUDY_SIGNALS = ("brake.tau", "mhsg.tau_m", "mhsg.w", "mhsg.P_el", "mhsg.T_lim",
                 "mhsg.tau_ref", "mhsg_cmd.y")


def _store_study_signals(m: Model) -> None:
    exp = m.experiment
    if exp.outputs == ["*"]:
        return
    names = set(m.compile().dae.names)
    exp.outputs = list(dict.fromkeys(list(exp.outputs) +
                                     [n for n in STUDY_SIGNALS if n in names]))


def controller_run(path: str | Path, overrides: dict[str, Any] | None, ctrl: str,
                   method: str, out: Path, command: list[str] | None = None,
                   csv: str | None = None, mat: bool = False,
                   send: Callable[[ControllerRun], None] | None = None,
                   settings: dict[str, Any] | None = None) -> ControllerRun:
    """Run the model with the controller `method` and write its run folder `out/method`.
    `send(run)` gets the run as soon as it is simulated (before its folder is written),
    so that the study's plots need not wait for the writing."""
    ov = dict(overrides or {})
    # "general+schedule": the method with the next cycle's torque from the schedule
    ov[f"{ctrl}.method"], _, pred = method.partition("+")
    if pred:
        ov[f"{ctrl}.predict"] = pred
    m = load(path, ov)
    _store_study_signals(m)
    res, err = simulate_run(m, command, **(settings or {}))
    run = ControllerRun(method, str(out / method))
    if err is None:
        run.indices = indices(m, res, ctrl)
        run.result = last_cycles(res)
        from .transition import cycle_traces
        run.traces = cycle_traces(res, float(m.components[ctrl].param["ratio"]))
        c = m.components[ctrl]
        st = getattr(c, "state", None) or {}
        run.state = {k: st[k] for k in ("estimate", "desired") if st.get(k) is not None}
        run.operating_point = operating_point(m, res)
        run.summary = dict(res.summary)
        if send is not None:
            send(run)
    write_run(m, res, out / method, csv=csv, mat=mat)
    run.summary = {k: v for k, v in res.summary.items() if k != "report_text"}
    if err is not None:
        run.error = str(err)
        run.interrupted = isinstance(err, SimulationInterrupted)
    return run


def run_mhsg_study(path: str | Path, out: Path, overrides: dict[str, Any] | None = None,
                   methods: list[str] | None = None, command: list[str] | None = None,
                   csv: str | None = None, mat: bool = False, jobs: int | None = 1,
                   **settings: Any) -> dict[str, Any]:
    """Run the model once per controller method (`methods`, default: the netlist's
    study: section), write a run folder per method under `out`, the table, summary.json
    and the plots. Returns the summary.

    jobs: processes for the controllers' runs (None or 0: the available cores, at most
    one per controller; 1: one after the other in this process). The results are the
    same either way (tests/test_results.py)."""
    from .study_parallel import run_controllers
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = load(path, overrides)
    spec = base.doc.get("study") or {}
    ctrl = str(spec.get("controller", "mhsg_ctrl"))
    methods = list(methods or spec.get("methods", ["none", "paper", "limit_aware"]))
    if "none" not in methods:
        methods.insert(0, "none")
    ratio = float(base.components[ctrl].param["ratio"])
    plot_jobs = study_plot_jobs(methods, ratio, out)
    plotted: dict[str, str | None] = {}
    early: dict[str, ControllerRun] = {}

    def arrived(run: ControllerRun) -> None:
        """A controller's run is simulated: draw the study's plots that it completes."""
        early[run.method] = run
        for fname, needs, fn in plot_jobs:
            if fname not in plotted and needs <= set(early):
                try:
                    plotted[fname] = fn(early)
                except Exception as exc:  # noqa: BLE001 - a plot must never lose the results
                    plotted[fname] = None
                    plot_errors.append(f"{fname}: {type(exc).__name__}: {exc}")
    plot_errors: list[str] = []
    done = run_controllers(path, overrides, ctrl, methods, out, command, csv, mat,
                           settings, jobs, arrived)
    # the errors of the runs, a failure before an interrupt before a run not started
    bad = sorted((r for r in (done[m] for m in methods if m in done) if r.error is not None),
                 key=lambda r: (r.interrupted, not Path(r.folder).exists()))
    if bad or len(done) < len(methods):
        from cdasys.solver.simulate import SimulationError
        first = bad[0] if bad else None
        cls = SimulationInterrupted if (first is None or first.interrupted) else \
            SimulationError
        msg = f"{first.method}: {first.error}" if first else "interrupted"
        err = cls(msg)
        err.out = Path(first.folder) if first else out  # type: ignore[attr-defined]
        raise err
    runs = {m: done[m].indices for m in methods}
    base_idx = runs["none"]
    for meth, idx in runs.items():
        if meth == "none":
            continue
        idx["torque_deviation_reduction"] = 1 - idx["torque_deviation"] / \
            base_idx["torque_deviation"]
        idx["peak_to_peak_reduction"] = 1 - idx["peak_to_peak"] / base_idx["peak_to_peak"]
    eta_gen = float(spec.get("generation_efficiency", GENERATION_EFFICIENCY))
    for meth, idx in runs.items():
        idx.update(charged_bsfc(done[meth].summary.get("engine") or {}, idx, eta_gen))
    none = done["none"]
    bound = None
    try:
        bound = study_bound(base, none.result, ctrl) if none.result is not None else None
    except (KeyError, ValueError) as exc:    # a netlist without the signals it needs
        log.warning("study: no bound (%s)", exc)
    if bound:
        bound_gaps(runs, bound)
    summary = {
        "status": "completed",
        "provenance": {**(none.summary.get("provenance") or {}),
                       "overrides": {str(k): override_text(v)
                                     for k, v in (overrides or {}).items()}},
        "model": str(path),
        "operating_point": none.operating_point,
        "controllers": {m: {k: _figure(k, v) for k, v in idx.items()}
                        for m, idx in runs.items()},
        **({"bound": {k: _figure(k, v) for k, v in bound.items()}} if bound else {}),
        # the paper's results (section 4.5), to compare with the controllers' figures
        "paper_results": [
            {"speed": {"value": 1000.0, "unit": "rpm"}, "BMEP": {"value": 2.0, "unit": "bar"},
             "torque_deviation_reduction": 0.98, "peak_to_peak_reduction": 0.26,
             "mhsg_average_power": {"value": 3.54, "unit": "kW"}},
            {"speed": {"value": 3000.0, "unit": "rpm"}, "BMEP": {"value": 2.0, "unit": "bar"},
             "torque_deviation_reduction": 0.38, "peak_to_peak_reduction": 0.10,
             "mhsg_average_power": {"value": 6.9, "unit": "kW"}}],
        "definitions": "torque of the engine and MHSG = brake torque + pulley ratio x MHSG "
                       "torque on the last cycle (0.5 deg); torque deviation = RMS of "
                       "T(theta) - T(theta - 720 deg / n_cyl); peak-to-peak = max - min; MHSG "
                       "average power = mean |T_m w_m| (no credit for regeneration)",
        "runs": {m: str(out / m) for m in runs},
        "engine": {m: done[m].summary.get("engine") for m in runs},
        "timings": {m: done[m].summary.get("timings") for m in runs},
    }
    text = study_table(runs, bound)
    fuel = [f"{m} {i['BSFC']:.1f}" + (f" / {i['BSFC_charged']:.1f}" if m != "none" else "")
            for m, i in runs.items() if "BSFC_charged" in i]
    if fuel:
        text += (f"\n  BSFC [g/kWh] (engine / with the MHSG's net electric energy charged at "
                 f"a generation efficiency of {eta_gen:g}): " + ", ".join(fuel))
    # the accounts of each run's converged cycle: the whole account of the engine
    # without MHSG torque (the first run if there is none), the closures of every run
    acc = {m: {k: done[m].summary.get(k) for k in ("energy_closure",
                                                    "loop_species_closure")}
           for m in runs if done[m].summary.get("accounts")}
    if acc:
        from ..accounts import accounts_text
        summary["accounts"] = acc
        first = "none" if "none" in acc else next(iter(acc))
        text += f"\n  {first}:\n" + accounts_text(done[first].summary["accounts"])
        text += "\n  energy closure (of the fuel energy) " + ", ".join(
            f"{m} {a['energy_closure']:.2e}" for m, a in acc.items()
            if a["energy_closure"] is not None)
    from .transition import study_transitions, transitions_text
    tr = study_transitions(base, {m: done[m].traces for m in methods})
    if tr is not None:
        summary["transitions"] = tr
        text += "\n" + transitions_text(tr)
    summary["table"] = text.splitlines()
    log.info("writing the study's plots and summary.json")
    for run in done.values():       # plots not drawn yet (runs that sent nothing early)
        if run.method not in early:
            arrived(run)
    files = [plotted[f] for f, _, _ in plot_jobs if plotted.get(f)]
    summary["plots"] = files
    if plot_errors:
        summary["plot_errors"] = plot_errors
    summary["files"] = files + ["summary.json"]
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    summary["report_text"] = text
    return summary


def _pct(x: float | None) -> str:
    return f"{100 * x:7.1f}%" if x is not None else "      -"


def study_table(runs: dict[str, dict[str, Any]], bound: dict[str, Any] | None = None
                ) -> str:
    """The table of the study. `clipped T/P`: share of the last cycle where the MHSG's
    set-point is beyond its torque / power limit (and clipped by the machine). With the
    bound: its rows (zero lag; the machine's lag) and the limit-aware controller's share
    of the paper controller's gap to it."""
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
    if bound:
        pp = f"{_pct(bound['peak_to_peak_bound_reduction']).strip()} PP bound"
        lines.append(f"  {'bound, zero lag':16s} {bound['torque_deviation']:10.2f} "
                     f"{_pct(bound['torque_deviation_reduction']):>8s} "
                     f"{bound['peak_to_peak']:10.2f} {_pct(bound['peak_to_peak_reduction']):>8s}"
                     f" {bound['mhsg_average_power'] / 1e3:11.3f}   ({pp})")
        if "lag_torque_deviation_reduction" in bound:
            lines.append(f"  {'bound, MHSG lag':16s} {'':10s} "
                         f"{_pct(bound['lag_torque_deviation_reduction']):>8s} {'':10s} "
                         f"{_pct(bound['lag_peak_to_peak_reduction']):>8s} "
                         f"{bound['lag_mhsg_average_power'] / 1e3:11.3f}")
    lines.append("  clipped T/P: share of the last cycle with the MHSG set-point beyond its "
                 "torque / power limit")
    if bound:
        lines.append(f"  bound: the best TD of any MHSG torque within the limits, from the "
                     f"engine torque without MHSG; the limits bind on "
                     f"{100 * bound['target_beyond_limit_share']:.0f} % of the cycle")
        la = runs.get("limit_aware") or {}
        if "bound_gap_closed" in la:
            lines.append(f"  limit-aware: {100 * la['bound_gap_closed']:.0f} % of the paper "
                         f"controller's gap to the zero-lag bound closed")
    return "\n".join(lines)


from .study_plots import study_plot_jobs, study_plots  # noqa: E402,F401  (their own file)
