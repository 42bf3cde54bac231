"""The commands of `cdasys` that inspect without simulating: `check` (a netlist's
compile steps and counts), `components` (the component library), `graph` (a netlist's
connection graph) and `analyze` (combustion analysis of pressure traces)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .commands import CliError, _load, _warn


def cmd_check(args: argparse.Namespace) -> int:
    model = _load(args)
    comp = model.compile()
    model.check_experiment()
    _warn(model)
    counts = comp.counts()
    print(f"{args.file}: ok")
    for k, v in counts.items():
        print(f"  {k.replace('_', ' '):16s} {v}")
    libs = model.libraries_loaded
    print(f"  {'library code':16s} " + (", ".join(str(p) for p in libs) +
                                         " (Python code run: trust its source)"
                                         if libs else "none"))
    if args.verbose:
        print("compile steps:")
        for name, t in comp.timings.items():
            st = comp.stages.get(name, {})
            extra = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in st.items())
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
