"""The `cdasys` command.

    cdasys [--version] [-v|-q] COMMAND ...
    cdasys run FILE [--out DIR [--force]] [--set NAME=VALUE ...] [--csv [SIGNALS]] [--mat]
               [--jobs N] [--safe]          (--jobs: a study's controllers on N processes)
    cdasys check FILE [--set ...] [--verbose] [--safe]
    cdasys components [NAME]
    cdasys graph FILE [--out FILE.png] [--safe]  (default: runs/<name>_graph.png)
    cdasys sweep FILE [--out DIR] [--jobs N] [--scheduler ADDRESS] [--set ...]
    cdasys analyze TRACE.csv [--geometry FILE]
    cdasys synth SPEC [--out DIR] [--jobs N] [--scheduler ADDRESS]
    cdasys calibrate DATA [--method lsq|grid|both] [--out DIR] [--jobs N] [--scheduler ...]

Bad input gives one line (file:line: what is wrong (how to fix it)) and exit code 2; a
failed simulation gives exit code 1 after writing what was computed, an interrupted one
(Ctrl-C) exit code 130, also after writing what was computed; an error of cdasys itself
(a bug) says so and gives exit code 70 (cdasys/failures.py). `--safe` imports no Python
code a netlist names (docs/robustness.md).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path
from typing import Any

EPILOG = """examples:
  cdasys run models/examples/two_inertias.yaml
  cdasys run models/examples/two_inertias.yaml --set J2.J="0.5 kg*m^2" --out runs/stiff
  cdasys run models/cda.yaml --set experiment.cycles=20
  cdasys check models/examples/orifice_discharge.yaml --verbose
  cdasys components Inertia
  cdasys graph models/examples/gear_train.yaml
  cdasys sweep models/sweeps/cda_map.yaml --jobs 2
  cdasys sweep models/sweeps/cda_map.yaml --scheduler tcp://10.0.0.5:8786
  cdasys synth models/calibration/synth.yaml --out data/synth
  cdasys calibrate data/synth --method both --jobs 2

Values carry units, as in netlists: --set cyl1.bore="72 mm". Run folders are never
overwritten. Netlist format: docs/netlist.md."""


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
    from cdasys.systems.study import run_mhsg_study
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
    print("  paper (1000 rpm, 2 bar): TD -98 %, PP -26 %, 3.54 kW; (3000 rpm, 2 bar): "
          "TD -38 %, PP -10 %, 6.9 kW")
    print(f"  {time.perf_counter() - t0:.1f} s; wrote {out}/summary.json, "
          f"{len(s.get('plots', []))} plots, and a run folder per controller")
    return 0


def _run_sensitivity(args: argparse.Namespace, model: Any) -> int:
    """A sensitivity study (systems/sensitivity.py): its points on local processes
    (--jobs), the points of an earlier run with the same settings reused (--out)."""
    from cdasys.systems.sensitivity import parse_spec, points, run_sensitivity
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
    from cdasys.systems.sweep import load_sweep, run_sweep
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
    from cdasys.systems.synth import generate, load_spec
    spec = load_spec(args.file)
    out = new_run_dir(Path(args.out) if args.out else Path("data") / Path(args.file).stem)
    print(f"cdasys: synth {args.file}: {len(spec.points)} points x {spec.cycles} cycles "
          f"-> {out}/")
    r = generate(spec, out, jobs=args.jobs, scheduler=args.scheduler)
    print(f"  wrote {out}/dataset.yaml and {r['points']} pressure files in "
          f"{r['wall_time']:.0f} s")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from cdasys.systems.calibrate import calibrate, report_text
    from cdasys.systems.pressure_data import load_data
    from cdasys.systems.run import new_run_dir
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


def cmd_check(args: argparse.Namespace) -> int:
    model = _load(args)
    comp = model.compile()
    model.check_experiment()
    _warn(model)
    counts = comp.counts()
    print(f"{args.file}: ok")
    for k, v in counts.items():
        print(f"  {k:16s} {v}")
    libs = model.libraries_loaded
    print(f"  {'library code':16s} " + (", ".join(str(p) for p in libs) +
                                         " (Python code run: trust its source)"
                                         if libs else "none"))
    if args.verbose:
        print("compile steps:")
        for name, t in comp.timings.items():
            st = comp.stages.get(name, {})
            extra = ", ".join(f"{k} {v}" for k, v in st.items())
            print(f"  {name:18s} {1000 * t:8.1f} ms  {extra}")
        print("states:", ", ".join(comp.dae.x))
        if comp.dae.z:
            print("algebraics:", ", ".join(comp.dae.z))
    return 0


def cmd_components(args: argparse.Namespace) -> int:
    import inspect

    from cdasys.components import load_all
    from cdasys.components import units as U
    from cdasys.components.base import Port, SampledBlock
    reg = load_all()
    if args.library:
        reg = _library_components(args.library)
    if args.name:
        if args.name not in reg:
            from cdasys.systems.netlist import did_you_mean
            raise CliError(f"no component type '{args.name}'"
                           + (f" ({did_you_mean(args.name, set(reg))})"
                              if did_you_mean(args.name, set(reg)) else ""))
        names = [args.name]
    else:
        names = list(reg)
    by_domain: dict[str, list[str]] = {}
    for n in names:
        by_domain.setdefault(reg[n].domain or "other", []).append(n)
    for dom, ns in sorted(by_domain.items()):
        print(f"[{dom}]")
        for n in ns:
            cls = reg[n]
            doc = (inspect.getdoc(cls) or "").strip().splitlines()
            kind = " (sampled block)" if issubclass(cls, SampledBlock) else ""
            print(f"  {n}{kind}: {doc[0] if doc else ''}")
            ports = []
            for k, d in cls.port_decls().items():
                kind_ = d.connector.kind if isinstance(d, Port) else d.kind
                arr = "[]" if isinstance(d, Port) and d.size is not None else ""
                ports.append(f"{k}{arr} ({kind_})")
            if ports:
                print(f"      ports: {', '.join(ports)}")
            for k, d in cls.param_decls().items():
                if d.kind in ("str", "int", "bool"):
                    dv = "required" if d.required else f"default {d.default!r}"
                    print(f"      {k} [{d.kind}] {dv}: {d.description}")
                else:
                    dv = "required" if d.required else f"default {d.default}"
                    print(f"      {k} [{U.pretty(d.unit)}] {dv}: {d.description}")
            if args.name:
                print()
                print("\n".join("      " + line for line in doc[1:]))
    return 0


def _library_components(paths: list[str]) -> dict[str, Any]:
    """The component types defined in the given Python files (a netlist's `library:`),
    or in the libraries of the given netlists."""
    import re

    from cdasys.components import load_all
    from cdasys.systems.build import load_library
    files: list[Path] = []
    for p in map(Path, paths):
        if p.suffix in (".yaml", ".yml"):
            from cdasys.systems.netlist import Overrides, expand, load_document
            files += [Path(lib) for lib, _ in expand(load_document(p), Overrides({})).libraries]
        else:
            files.append(p)
    mods = set()
    for f in files:
        load_library(f, str(f))
        mods.add("cdasys_user_" + re.sub(r"\W", "_", str(f.resolve())))
    return {n: c for n, c in load_all().items() if c.__module__ in mods}


def cmd_graph(args: argparse.Namespace) -> int:
    from cdasys.systems.graphplot import draw_graph
    model = _load(args)
    name = Path(args.file).stem + "_graph.png"
    out = Path(args.out) if args.out else Path("runs") / name
    if out.is_dir():
        out = out / name
    out.parent.mkdir(parents=True, exist_ok=True)
    draw_graph(model, out)
    print(f"wrote {out} ({model.graph.number_of_nodes()} components, "
          f"{model.graph.number_of_edges()} connections)")
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    """Combustion analysis of measured or simulated pressure traces (CSV)."""
    import csv
    import json

    import numpy as np

    from cdasys.components import units as U
    from cdasys.components.engine.analysis import UNITS, analyze_cycle

    path = Path(args.file)
    if not path.exists():
        raise CliError(f"no such file: {path}")
    geom = _geometry(args)
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].startswith("#")]
    if len(rows) < 3:
        raise CliError(f"{path}: expected a header and rows of crank angle, pressure...")
    header = rows[0]

    def unit_of(col: str, default: str) -> str:
        return col[col.index("[") + 1:col.rindex("]")] if "[" in col and "]" in col else default

    try:
        data = np.array([[float(x) for x in r] for r in rows[1:]])
    except ValueError as exc:
        raise CliError(f"{path}: a value is not a number ({exc})") from None
    a_unit = unit_of(header[0], "deg")
    theta = np.degrees(U.to_si(data[:, 0], a_unit))
    results = []
    for j in range(1, data.shape[1]):
        p = U.to_si(data[:, j], unit_of(header[j], args.pressure_unit))
        results.append(analyze_cycle(theta, p, geom, gamma=args.gamma))
    keys = list(results[0])
    scale = {k: (1e-5 if UNITS.get(k) == "bar" else 1.0) for k in keys}
    print(f"{path.name}: {len(results)} cycle(s); bore {geom.bore * 1e3:g} mm, stroke "
          f"{geom.stroke * 1e3:g} mm, rod {geom.rod * 1e3:g} mm, CR {geom.cr:g}")
    print(f"  {'':9s}" + "".join(f"{k + ' [' + UNITS.get(k, '1') + ']':>22s}" for k in keys))
    for i, r in enumerate(results):
        print(f"  {'cycle ' + str(i + 1):9s}" + "".join(f"{r[k] * scale[k]:22.4f}"
                                                       for k in keys))
    if len(results) > 1:
        mean = {k: float(np.nanmean([r[k] for r in results])) for k in keys}
        print(f"  {'mean':9s}" + "".join(f"{mean[k] * scale[k]:22.4f}" for k in keys))
    if args.json:
        Path(args.json).write_text(json.dumps(
            [{k: {"value": r[k] * scale[k], "unit": UNITS.get(k, "1")} for k in keys}
             for r in results], indent=2))
        print(f"  wrote {args.json}")
    return 0


def _geometry(args: argparse.Namespace) -> Any:
    from cdasys.components import units as U
    from cdasys.components.engine.analysis import PAPER_ENGINE, Geometry
    vals = {"bore": PAPER_ENGINE.bore, "stroke": PAPER_ENGINE.stroke,
            "rod": PAPER_ENGINE.rod, "cr": PAPER_ENGINE.cr}
    if args.geometry:
        from cdasys.systems.yamlio import load_yaml
        doc = load_yaml(args.geometry)
        for k in vals:
            if k in doc:
                mag, u = U.parse_quantity(doc[k])
                vals[k] = float(U.to_si(mag, u))
    for k in vals:
        v = getattr(args, k, None)
        if v is not None:
            mag, u = U.parse_quantity(v)
            if k != "cr" and not U.same_dimension(u, "m"):
                raise CliError(f"--{k} {v}: give a length, e.g. '72 mm'")
            vals[k] = float(U.to_si(mag, u))
    return Geometry(vals["bore"], vals["stroke"], vals["rod"], vals["cr"])


def _worker_options(p: argparse.ArgumentParser, jobs: int = 0,
                    jobs_help: str = "local processes (default: the number of CPUs)"
                    ) -> None:
    """--jobs and --scheduler of the commands that run on workers."""
    p.add_argument("--jobs", "-j", type=int, default=jobs, help=jobs_help)
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster, e.g. tcp://host:8786 (pip install "
                        "'dask[distributed]')")


def _safe_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--safe", "--no-library", dest="safe", action="store_true",
                   help="import no Python code: refuse a netlist (or subsystem) that names "
                        "a library: (a netlist from someone else can run anything)")


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cdasys", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Acausal, unit-checked models of cylinder-deactivation engines with a "
                    "48V mild-hybrid starter-generator: netlists in YAML, compiled to CasADi.",
        epilog=EPILOG)
    from cdasys.systems.provenance import version_text
    p.add_argument("--version", action="version", version=version_text())
    p.add_argument("-v", "--verbose", action="count", default=0, dest="log_verbose",
                   help="more messages (-vv: debug, with the solver's own)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="only results and errors: no phase messages, no progress")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    r = sub.add_parser("run", help="simulate a netlist and write a run folder",
                       description="Simulate FILE and write results.nc (every signal, "
                       "netCDF4), summary.json and plots into a new run folder; "
                       "timeseries.csv and the dsres timeseries.mat on request.")
    r.add_argument("file", help="netlist (YAML)")
    r.add_argument("--out", help="run folder (default: runs/<name>, never overwritten)")
    r.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a parameter or experiment setting, with units")
    r.add_argument("--compiled", action="store_true",
                   help="compile the right-hand side to C (cached by model hash)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--single", action="store_true",
                   help="run the netlist once, without the study it describes")
    r.add_argument("--csv", nargs="?", const="*", metavar="SIGNALS",
                   help="also write timeseries.csv: every signal, or the comma-separated "
                        "names and patterns given (e.g. 'cyl*.cyl.p,brake.tau')")
    r.add_argument("--mat", action="store_true",
                   help="also write timeseries.mat (the dsres .mat of Modelica tools)")
    r.add_argument("--force", action="store_true",
                   help="write into a non-empty --out folder (the files of the earlier "
                        "run there are removed)")
    _safe_option(r)
    r.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                   help="a study (models/cda.yaml): run its controllers on N local "
                        "processes (default: the available cores; 1: one after the "
                        "other)")
    r.set_defaults(fn=cmd_run)
    c = sub.add_parser("check", help="validate a netlist and print its size, no simulation")
    c.add_argument("file")
    c.add_argument("--set", action="append", metavar="NAME=VALUE")
    c.add_argument("--verbose", "-v", action="store_true", help="show each compile step")
    _safe_option(c)
    c.set_defaults(fn=cmd_check)
    k = sub.add_parser("components", help="list component types with ports and parameters")
    k.add_argument("name", nargs="?", help="one type, with its documentation")
    k.add_argument("--library", action="append", metavar="FILE",
                   help="list the components of a library file (Python), or of the "
                        "library: files of a netlist")
    k.set_defaults(fn=cmd_components)
    g = sub.add_parser("graph", help="draw the netlist graph (PNG)")
    g.add_argument("file")
    g.add_argument("--out", help="PNG file or folder (default: runs/<name>_graph.png)")
    g.add_argument("--set", action="append", metavar="NAME=VALUE")
    _safe_option(g)
    g.set_defaults(fn=cmd_graph)
    w = sub.add_parser(
        "sweep", help="run a grid of operating points (local processes or Dask)",
        description="Run every point of a sweep file's grid (each a full run, or the "
        "model's MHSG study) and write sweeps/<name>/sweep.csv and maps. Each point is "
        "written when it finishes; running again computes only what is missing. Exit "
        "code 3 when points failed (recorded in the table), 130 when interrupted.")
    w.add_argument("file", help="sweep file (YAML: model, grid, set)")
    w.add_argument("--out", help="sweep folder (default: sweeps/<name>; reused to resume)")
    _worker_options(w)
    w.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override for every point (a change reruns all points)")
    w.add_argument("--retry-failed", action="store_true", help="run failed points again")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    w.set_defaults(fn=cmd_sweep)
    y = sub.add_parser(
        "synth", help="write a synthetic pressure data set from the model",
        description="Run the model at each point of a synth spec with known flame "
        "multipliers and write a data set (dataset.yaml and one pressure CSV per point) "
        "with cycle-to-cycle variation and sensor noise, for testing the calibration.")
    y.add_argument("file", help="synth spec (YAML: truth, cycles, ccv, noise, points)")
    y.add_argument("--out", help="data set folder (default: data/<spec name>)")
    _worker_options(y)
    y.set_defaults(fn=cmd_synth)
    c = sub.add_parser(
        "calibrate", help="fit the flame multipliers to measured cylinder pressure",
        description="Fit C_DE, C_FKG, C_TFS and C_TLS to a pressure data set (a folder "
        "with dataset.yaml, docs/calibration.md): the paper's grid search, a "
        "least-squares fit with CasADi sensitivities, or both; parallel over operating "
        "points. Writes calibration.json, accuracy.csv (R^2 and RMSE per mode, the "
        "paper's Tables 3-5) and traces.png.")
    c.add_argument("data", help="data set folder (or its dataset.yaml)")
    c.add_argument("--method", choices=["lsq", "grid", "both"], default="lsq",
                   help="lsq (default), grid, or both")
    c.add_argument("--out", help="report folder (default: calibrations/<data set>)")
    _worker_options(c, jobs=1,
                    jobs_help="local processes (default 1: each point's model is small)")
    c.add_argument("--grid-n", type=int, default=5, help="grid values per multiplier")
    c.add_argument("--grid-levels", type=int, default=4, help="grid refinements + 1")
    c.add_argument("--ccv", default="auto",
                   help="cycle-to-cycle spread sigma in the model of the mean cycle: auto "
                        "(estimated from the data, default) or a number (0: the plain "
                        "mean)")
    c.set_defaults(fn=cmd_calibrate)
    a = sub.add_parser(
        "analyze", help="combustion analysis of pressure traces (IMEP, MFB, ...)",
        description="Analyse cylinder pressure traces: IMEP gross and net, PMEP, PcylMax "
        "and its angle, heat release, MFB10/50/90 and burn duration, per cycle. FILE is a "
        "CSV: the first column the crank angle (0 = firing TDC; header e.g. 'theta [deg]'),"
        " then one column of pressure per cycle (header e.g. 'p1 [bar]'). The geometry "
        "defaults to the paper's engine (72 x 97 mm, rod 152.2 mm, CR 12).")
    a.add_argument("file")
    a.add_argument("--geometry", help="YAML with bore, stroke, rod, cr (with units)")
    a.add_argument("--bore")
    a.add_argument("--stroke")
    a.add_argument("--rod")
    a.add_argument("--cr")
    a.add_argument("--gamma", type=float, default=1.32,
                   help="ratio of heat capacities for the heat release (default 1.32)")
    a.add_argument("--pressure-unit", default="bar",
                   help="unit of pressure columns without [unit] (default bar)")
    a.add_argument("--json", help="also write the indices to this JSON file")
    a.set_defaults(fn=cmd_analyze)
    return p


class _PhaseHandler(logging.StreamHandler):
    """Phase messages on stderr, held back until the model has passed its checks (the
    first C compile or integration message): bad input stays one line of error."""

    START = ("C compile", "integration", "study:")

    def __init__(self, stream: Any, hold: bool):
        super().__init__(stream)
        self.held: list[logging.LogRecord] | None = [] if hold else None

    def emit(self, record: logging.LogRecord) -> None:
        if self.held is not None and record.levelno < logging.WARNING:
            self.held.append(record)
            if not str(record.msg).startswith(self.START):
                return
            held, self.held = self.held, None
            for r in held:
                super().emit(r)
            return
        super().emit(record)

    def drop(self) -> None:
        if self.held is not None:
            self.held = []


def setup_logging(verbose: int, quiet: bool) -> None:
    """Messages of the phases (pipeline, C compile, integration, writing) on stderr:
    INFO by default, WARNING with -q, DEBUG with -vv (with the solver's messages); at
    the default level the loading phases are held back until the model passed its
    checks."""
    level = logging.WARNING if quiet else (logging.DEBUG if verbose >= 2 else logging.INFO)
    logger = logging.getLogger("cdasys")
    logger.setLevel(level)
    for h in [h for h in logger.handlers if getattr(h, "_cdasys", False)]:
        logger.removeHandler(h)
    h = _PhaseHandler(sys.stderr, hold=verbose < 1)
    h.setFormatter(logging.Formatter("cdasys: %(message)s"))
    h._cdasys = True  # type: ignore[attr-defined]
    logger.addHandler(h)
    logger.propagate = False
    for stream in (sys.stdout, sys.stderr):
        try:  # lines appear as they are written, also in a pipe or a file
            stream.reconfigure(line_buffering=True)  # type: ignore[union-attr]
        except (AttributeError, ValueError):
            pass


def _interrupt_in_finalizer(unraisable: Any) -> None:
    """sys.unraisablehook: a Ctrl-C that lands in an object's __del__ (a pipe of a
    process pool being collected) cannot be raised there, and Python would print it
    with a traceback and lose it. It is given back to the main thread instead
    (`_thread.interrupt_main`, as if the signal came again, from a short-lived thread
    10 ms later: raised in the main thread once this hook has returned, at its next safe
    point); anything else goes to the default hook. The thread is started without
    waiting for it (a `threading.Timer`'s start() waits, and under load its interrupt
    landed in that wait, inside this hook, and was lost)."""
    if unraisable.exc_type is KeyboardInterrupt:
        import _thread
        import time

        def later() -> None:
            time.sleep(0.01)
            _thread.interrupt_main()
        _thread.start_new_thread(later, ())
        return
    sys.__unraisablehook__(unraisable)


def main(argv: list[str] | None = None) -> int:
    from cdasys.components.base import ComponentError
    from cdasys.solver.flatten import CompileError
    from cdasys.solver.simulate import SimulationError, SimulationInterrupted
    from cdasys.systems.run import RunFolderError
    from cdasys.systems.yamlio import NetlistError
    parser = make_parser()
    args = parser.parse_args(argv)
    args.verbose_level = max(getattr(args, "log_verbose", 0),
                             1 if getattr(args, "verbose", False) is True else 0)
    setup_logging(getattr(args, "log_verbose", 0), getattr(args, "quiet", False))
    sys.unraisablehook = _interrupt_in_finalizer
    if not getattr(args, "fn", None):
        parser.print_help()
        return 2
    try:
        return int(args.fn(args) or 0)
    except (NetlistError, CompileError, ComponentError, CliError, RunFolderError) as exc:
        for h in logging.getLogger("cdasys").handlers:
            if isinstance(h, _PhaseHandler):
                h.drop()
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except SimulationInterrupted as exc:
        out = getattr(exc, "out", None)
        tail = f"; the results up to then are in {out}/" if out else ""
        print(f"interrupted: {exc}{tail}", file=sys.stderr)
        return 130
    except SimulationError as exc:
        out = getattr(exc, "out", None)
        tail = f"; results up to the failure are in {out}/" if out else ""
        print(f"error: {exc}{tail}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - told apart: user code, or a bug of cdasys
        from cdasys.failures import describe
        msg, code = describe(exc)
        print(f"error: {msg}", file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
