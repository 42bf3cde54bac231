"""The commands of `cdasys` that run models (`run`: a model, its MHSG study or its
sensitivity study; `sweep`, `synth`, `calibrate`), their shared argument helpers and
what they print. The parser and the error handling: `cli.py`."""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path
from typing import Any

log = logging.getLogger("cdasys")


class CliError(Exception):
    pass


def _parse_sets(items: list[str]) -> dict[str, Any]:
    """`--set NAME=VALUE` as overrides, each value read as YAML with the bounds of a
    netlist and reported at `--set NAME`."""
    import re

    from cdasys.systems.netlist import At
    from cdasys.systems.yamlio import clip, load_value
    out: dict[str, Any] = {}
    for it in items or []:
        if "=" not in it:
            raise CliError(f"--set '{clip(it)}': write NAME=VALUE, e.g. --set "
                           "J1.J=\"0.2 kg*m^2\"")
        k, v = it.split("=", 1)
        k, v = k.strip(), v.strip()
        if not re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*", k):
            raise CliError(f"--set '{clip(it)}': '{clip(k)}' is not a parameter name (write "
                           "component.parameter, e.g. J1.J)")
        where = f"--set {k}"
        val = load_value(v, where) if v else None
        if isinstance(val, dict):
            raise CliError(f"{where}: '{clip(v)}' is a mapping, not a value (quote it, or "
                           "write a number with a unit, e.g. 0.2 kg*m^2)")
        out[k] = At(val if not isinstance(val, (dict, list)) or k.endswith("outputs")
                    else v, where)
    return out


def _load(args: argparse.Namespace) -> Any:
    from cdasys.systems.model import load
    return load(args.file, _parse_sets(getattr(args, "set", None) or []),
                libraries=not getattr(args, "safe", False))


def _warn(model: Any) -> None:
    for w in getattr(model, "warnings", []):
        print(f"warning: {w}", file=sys.stderr)


def _run_folder(args: argparse.Namespace) -> Path:
    """The run folder, reserved before any simulation: --out (refused when not empty,
    unless --force; checked for writing) or a new runs/<name>[-k]."""
    from cdasys.systems.run import reserve_run_dir, use_run_dir
    if args.out:
        return use_run_dir(Path(args.out), force=args.force)
    return reserve_run_dir(Path("runs") / Path(args.file).stem)


def _command() -> list[str]:
    return ["cdasys", *sys.argv[1:]]


def cmd_run(args: argparse.Namespace) -> int:
    from cdasys.systems.run import run_model
    model = _load(args)
    # after loading: bad input stays one line of error (tests/test_errors.py)
    log.info("pipeline: %s loaded (%d components)", args.file, len(model.components))
    if model.doc.get("study") and not args.single:
        return _run_study(args, model)
    settings: dict[str, Any] = {}
    if args.compiled:
        settings["compiled"] = True
    if args.no_progress or args.quiet:
        settings["progress"] = False
    model.compile()
    _warn(model)
    out = _run_folder(args)
    print(f"cdasys: {args.file} -> {out}/")
    t0 = time.perf_counter()
    try:
        res = run_model(model, out, csv=args.csv, mat=args.mat, command=_command(),
                        **settings)
    except Exception as exc:
        _remove_if_empty(out)
        if getattr(exc, "result", None) is not None:
            _print_run(exc.result.summary, out, time.perf_counter() - t0)
        raise
    _print_run(res.summary, out, time.perf_counter() - t0)
    return 0


def _remove_if_empty(out: Path) -> None:
    try:
        out.rmdir()      # only when nothing was written
    except OSError:
        pass


def _print_run(s: dict[str, Any], out: Path, wall: float) -> None:
    c = s.get("counts", {})
    rtf = s.get("real_time_factor", {}).get("value")
    print(f"  {c.get('components')} components, {c.get('equations')} equations, "
          f"{c.get('states')} states, {c.get('algebraics')} algebraics; solver {s.get('solver')}")
    if rtf:
        tim = s.get("timings", {})
        setup = sum(v["value"] for k, v in tim.items() if k not in ("simulation",
                                                                    "writing"))
        print(f"  simulated {s['simulated_time']['value']:.4g} s in "
              f"{tim.get('simulation', {}).get('value', wall):.3g} s (real-time factor "
              f"{rtf:.3g}); build and compile {setup:.3g} s")
    ov = s.get("provenance", {}).get("overrides")
    if ov:
        print("  overrides: " + ", ".join(f"{k}={v}" for k, v in ov.items()))
    if s.get("stopped_by"):
        print(f"  stopped by {s['stopped_by']}")
    report = s.get("report_text")
    if report:
        print(report)
    if s.get("status", "completed") != "completed":
        print(f"  status: {s['status']}")
    files = s.get("files") or []
    if files:
        print(f"  wrote {out}/: {', '.join(files)}")


def _run_study(args: argparse.Namespace, model: Any) -> int:
    from cdasys.systems.studies.study import run_mhsg_study
    spec = model.doc["study"]
    if isinstance(spec, dict) and spec.get("type") == "sensitivity":
        return _run_sensitivity(args, model)
    out = _run_folder(args)
    methods = list(spec.get("methods", ["none", "paper", "limit_aware"]))
    print(f"cdasys: {args.file} -> {out}/ (MHSG study: {', '.join(methods)})")
    settings: dict[str, Any] = {}
    if args.no_progress or args.quiet:
        settings["progress"] = False
    if args.jobs is not None and args.jobs < 0:
        raise CliError("--jobs must be 0 (the available cores) or more")
    t0 = time.perf_counter()
    s = run_mhsg_study(args.file, out, _parse_sets(getattr(args, "set", None) or []),
                       command=_command(), csv=args.csv, mat=args.mat,
                       jobs=args.jobs or None, **settings)
    op = s.get("operating_point", {})
    if op:
        print("  operating point: " + ", ".join(_op_text(k, v) for k, v in op.items()))
    ov = s.get("provenance", {}).get("overrides")
    if ov:
        print("  overrides: " + ", ".join(f"{k}={v}" for k, v in ov.items()))
    print(s["report_text"])
    unconv = [m for m, e in (s.get("engine") or {}).items()
              if isinstance(e, dict) and e.get("converged") is False]
    if unconv:
        print(f"  warning: not converged ({', '.join(unconv)}): the indices are of a cycle "
              "still changing; give more experiment.cycles")
    print("  paper " + "; ".join(
        f"({p['speed']['value']:g} rpm, {p['BMEP']['value']:g} bar): "
        f"TD -{100 * p['torque_deviation_reduction']:.0f} %, "
        f"PP -{100 * p['peak_to_peak_reduction']:.0f} %, "
        f"{p['mhsg_average_power']['value']:g} kW" for p in s.get("paper_results", [])))
    print(f"  {time.perf_counter() - t0:.1f} s; wrote {out}/summary.json, "
          f"{len(s.get('plots', []))} plots, and a run folder per controller")
    return 0


def _run_sensitivity(args: argparse.Namespace, model: Any) -> int:
    """A sensitivity study (systems/studies/sensitivity.py): its points on local processes
    (--jobs), the points of an earlier run with the same settings reused (--out)."""
    from cdasys.systems.studies.sensitivity import parse_spec, points, run_sensitivity
    spec = parse_spec(model, args.file)
    out = Path(args.out) if args.out else Path("runs") / Path(args.file).stem
    if args.jobs is not None and args.jobs < 0:
        raise CliError("--jobs must be 0 (the available cores) or more")
    print(f"cdasys: {args.file} -> {out}/ (sensitivity study: {len(spec['assumptions'])} "
          f"assumptions, {len(points(spec)) + spec['best_case']} points, each an MHSG study of "
          f"{', '.join(spec['methods'])})")
    t0 = time.perf_counter()
    s = run_sensitivity(args.file, out, _parse_sets(getattr(args, "set", None) or []),
                        jobs=args.jobs or None,
                        progress=not (args.no_progress or args.quiet))
    print(s["report_text"])
    print(f"  {time.perf_counter() - t0:.1f} s; wrote {out}/summary.json, "
          f"{', '.join(s.get('plots', []))} and a folder per point under {out}/points/")
    if s["status"] == "interrupted":
        print("  interrupted: the finished points are kept; run the same command again "
              "to compute the missing", file=sys.stderr)
        return 130
    return 0 if not s["failed_points"] else 3


def _op_text(k: str, v: Any) -> str:
    if k == "mode":
        return f"mode {v['value']} cylinders"
    if isinstance(v, dict):
        return f"{k.replace('_', ' ')} {v['value']:.4g} {v['unit']}"
    return f"{k.replace('_', ' ')} {', '.join(v) or 'none'}"


def cmd_sweep(args: argparse.Namespace) -> int:
    from cdasys.systems.studies.sweep import load_sweep, run_sweep
    sw = load_sweep(args.file)
    for k, v in _parse_sets(getattr(args, "set", None) or []).items():
        sw.common[k] = v.value
        sw.where[k] = v.where
    out = Path(args.out) if args.out else Path("sweeps") / Path(args.file).stem
    print(f"cdasys: sweep {args.file} ({' x '.join(f'{len(v)} {n}' for n, _, v in sw.axes)})"
          f" -> {out}/")
    t0 = time.perf_counter()
    r = run_sweep(sw, out, jobs=args.jobs, scheduler=args.scheduler,
                  progress=not args.no_progress, retry_failed=args.retry_failed)
    el = time.perf_counter() - t0
    rate = r["computed"] / el * 60 if r["computed"] and el > 0 else 0.0
    print(f"  computed {r['computed']} points, reused {r['reused']}, failed "
          f"{len(r['failed'])}; {el:.1f} s" + (f" ({rate:.2f} points per minute)"
                                                if rate else ""))
    for k in r["failed"][:10]:
        print(f"  failed: {k} (see {out}/points/{k}.json)")
    print(f"  wrote {r['table']}" + (f" and {len(r['plots'])} maps" if r["plots"] else ""))
    if r["interrupted"]:
        print(f"  interrupted: the finished points are kept; run the same command again "
              f"to compute the {r['points'] - r['reused'] - r['computed']} missing",
              file=sys.stderr)
        return 130
    return 3 if r["failed"] else 0


def cmd_synth(args: argparse.Namespace) -> int:
    from cdasys.systems.run import new_run_dir
    from cdasys.systems.studies.synth import generate, load_spec
    spec = load_spec(args.file)
    out = new_run_dir(Path(args.out) if args.out else Path("data") / Path(args.file).stem)
    print(f"cdasys: synth {args.file}: {len(spec.points)} points x {spec.cycles} cycles "
          f"-> {out}/")
    r = generate(spec, out, jobs=args.jobs, scheduler=args.scheduler)
    print(f"  wrote {out}/dataset.yaml and {r['points']} pressure files in "
          f"{r['wall_time']:.0f} s")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from cdasys.systems.run import new_run_dir
    from cdasys.systems.studies.calibrate import calibrate, report_text
    from cdasys.systems.studies.pressure_data import load_data
    ccv: float | str = "auto"
    if args.ccv != "auto":
        try:
            ccv = float(args.ccv)
        except ValueError:
            raise CliError(f"--ccv {args.ccv}: write auto or a number, e.g. 0.03") from None
        if ccv < 0:
            raise CliError("--ccv must not be negative")
    data = load_data(args.data)
    if args.grid_n < 2 or args.grid_levels < 1:
        raise CliError("--grid-n must be at least 2 and --grid-levels at least 1")
    out = new_run_dir(Path(args.out) if args.out else Path("calibrations") /
                      Path(args.data).resolve().name)
    print(f"cdasys: calibrate {args.data} ({args.method}) -> {out}/")
    r = calibrate(data, out, method=args.method, jobs=args.jobs, scheduler=args.scheduler,
                  grid_n=args.grid_n, grid_levels=args.grid_levels, ccv=ccv)
    print(report_text(r))
    print(f"  wrote {', '.join(r['files'])} in {out}/ ({r['wall_time']:.1f} s)")
    return 0
