"""From expanded netlist specs to checked Component objects and the netlist graph.

Everything that can be checked before any maths is checked here, with the file and line
of the netlist: unknown component types ("did you mean"), unknown parameters and ports,
values that are not numbers, wrong dimensions, values out of range, missing required
parameters, ports of different kinds connected, ports left unconnected that need a
connection, and a netlist that connects nothing.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import networkx as nx

import cdasys.components  # noqa: F401  (registers the library)
from cdasys.components import units as U
from cdasys.components.base import (
    REGISTRY,
    Component,
    ComponentError,
    Port,
    RealInput,
    RealOutput,
    TableInput,
    TableOutput,
)
from cdasys.solver.flatten import Connection
from cdasys.solver.usercode import USER_MODULE_PREFIX, user_call

from .netlist import ComponentSpec, Expanded, did_you_mean
from .values import MAX_PORTS, MAX_TABLE, convert_value, start_value, unit_text
from .yamlio import NetlistError, clip, path_kind

_PORT = re.compile(r"^([A-Za-z_]\w*)(?:\[(\d{1,9})\])?$")


def load_library(path: Path, where: str) -> None:
    """Import a Python file of user components (its classes register themselves).

    This runs the file's code: a netlist from someone else can run anything
    (docs/netlist.md, `cdasys check --safe`). A failure in the file is reported at the
    netlist line that names it, with the file's own line."""
    kind = path_kind(path)
    if kind in ("missing", "bad"):
        raise NetlistError(f"library file not found: {clip(path)}", where,
                           "the path is relative to the netlist that names it")
    if kind != "file" or path.suffix != ".py":
        raise NetlistError(f"library {clip(path)} is not a Python file (.py)", where)
    name = USER_MODULE_PREFIX + re.sub(r"\W", "_", str(path.resolve()))
    if name in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise NetlistError(f"cannot import {clip(path)}", where)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except ComponentError as exc:
        del sys.modules[name]
        raise NetlistError(str(exc), where) from None
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - the user's file, said as such
        del sys.modules[name]
        line = _line_in(exc, path)
        what = f"{type(exc).__name__}: {clip(exc, 120)}" if str(exc) else type(exc).__name__
        raise NetlistError(f"importing {path.name}{line} failed: {what}", where,
                           "fix the library file") from None


def _line_in(exc: BaseException, path: Path) -> str:
    """' (line N)' of the deepest frame of the traceback in `path`, or a syntax error's."""
    if isinstance(exc, SyntaxError) and exc.lineno:
        return f" (line {exc.lineno})"
    tb, line = exc.__traceback__, None
    target = str(path.resolve())
    while tb is not None:
        if str(Path(tb.tb_frame.f_code.co_filename).resolve()) == target:
            line = tb.tb_lineno
        tb = tb.tb_next
    return f" (line {line})" if line else ""


def make_component(spec: ComponentSpec, port_sizes: dict[str, int]) -> Component:
    cls = REGISTRY.get(spec.type)
    tw = getattr(spec, "type_where", spec.where)
    if cls is None:
        raise NetlistError(f"unknown component type '{spec.type}' (component {spec.path})",
                           tw, did_you_mean(spec.type, set(REGISTRY)) or
                           "`cdasys components` lists the types")
    decls = cls.param_decls()
    for k, (_, w) in spec.params.items():
        if k not in decls:
            raise NetlistError(f"{spec.path} ({spec.type}) has no parameter '{k}'", w,
                               did_you_mean(k, set(decls)) or
                               (f"its parameters: {', '.join(decls)}" if decls else
                                "it has no parameters"))
    values: dict[str, Any] = {}
    # structural text/int/bool parameters first: units may refer to them
    for k, d in decls.items():
        if d.kind in ("str", "int", "bool") and k in spec.params:
            v, w = spec.params[k]
            values[k] = convert_value(spec.path, spec.type, k, d, v, w, "1")
    # infer "@unit" parameters from the values given
    for k, d in decls.items():
        if k in spec.params and d.kind in ("real", "array") and d.unit.startswith("@") \
                and re.fullmatch(r"@\w+", d.unit):
            up = d.unit[1:]
            if up not in values and up not in spec.params:
                v, w = spec.params[k]
                _, u = unit_text(v, w)
                values[up] = u
    for k, d in port_sizes.items():
        if k not in values and k not in spec.params:
            values[k] = d
    _check_structure(spec, cls, values)
    tmp = cls.__new__(cls)
    tmp.param = {k: (v if k in values else decls[k].default) for k, v in
             {**{k: None for k in decls}, **values}.items()}
    for k, d in decls.items():
        if d.kind in ("real", "array") and k in spec.params:
            v, w = spec.params[k]
            expected = tmp.expand_unit(d.unit)
            values[k] = convert_value(spec.path, spec.type, k, d, v, w, expected)
    missing = [k for k, d in decls.items() if d.required and k not in values]
    if missing:
        d = decls[missing[0]]
        unit = tmp.expand_unit(d.unit)
        raise NetlistError(f"{spec.path} ({spec.type}) needs parameter '{missing[0]}' "
                           f"[{U.pretty(unit)}]: {d.description}", spec.where,
                           f"add it under params:, e.g. {missing[0]}: 1 {U.pretty(unit)}"
                           if d.kind in ("real", "array") else "add it under params:")
    try:
        comp = user_call((cls, spec.path), "__init__", cls, spec.path, values)
    except ComponentError as exc:
        raise NetlistError(str(exc), spec.where) from None
    # start values
    vdecls = cls.var_decls()
    for k, (v, w) in spec.start.items():
        if k not in vdecls:
            raise NetlistError(f"{spec.path} ({spec.type}) has no variable '{clip(k)}' to "
                               "start", w, did_you_mean(k, set(vdecls)) or
                               (f"its variables: {', '.join(vdecls)}" if vdecls else
                                "it has no variables"))
        comp.start[k] = start_value(spec, k, vdecls[k], v, w)
    try:
        user_call(comp, "check_parameters", comp.check_parameters)
    except (ValueError, ComponentError) as exc:
        # at the line of the parameter the message names, when it was given
        named = re.findall(r"\b\w+\b", str(exc))
        w = next((spec.params[n][1] for n in named if n in spec.params), spec.where)
        raise NetlistError(f"{spec.path} ({spec.type}): {exc}", w) from None
    return comp


def _check_structure(spec: ComponentSpec, cls: type[Component], values: dict[str, Any]
                     ) -> None:
    """Structural parameters that size ports and tables count from 1 (to MAX_PORTS or
    MAX_TABLE), and a text parameter that is the unit of other declarations is a unit."""
    for d in cls.declarations.values():
        size = getattr(d, "size", None)
        if isinstance(size, str) and size in values:
            n = values[size]
            top = MAX_PORTS if isinstance(d, Port) else MAX_TABLE
            if isinstance(n, int) and not isinstance(n, bool) and not 1 <= n <= top:
                w = spec.params.get(size, (None, spec.where))[1]
                raise NetlistError(f"{spec.path} ({spec.type}), parameter {size} must be "
                                   f"from 1 to {top}, got {n}", w)
        unit = getattr(d, "unit", None)
        for ref in re.findall(r"@(\w+)", unit) if isinstance(unit, str) else []:
            u = values.get(ref)
            if isinstance(u, str):
                try:
                    U.unit(u)
                except U.UnitError as exc:
                    w = spec.params.get(ref, (None, spec.where))[1]
                    raise NetlistError(f"{spec.path} ({spec.type}), parameter {ref}: {exc}",
                                       w, "write a unit pint knows, e.g. N*m, rad/s, "
                                       "bar") from None


# ----------------------------------------------------------------------- graph


@dataclass
class PortRef:
    comp: str
    port: str
    index: int | None
    decl: Any

    @property
    def path(self) -> str:
        return f"{self.comp}.{self.port}" + (f"[{self.index}]" if self.index else "")


def _parse_ref(ref: str, specs: dict[str, ComponentSpec], where: str) -> tuple[str, str,
                                                                               int | None]:
    comp, port = ref.rsplit(".", 1)
    if comp not in specs:
        raise NetlistError(f"'{ref}': no component '{comp}'", where,
                           did_you_mean(comp, set(specs)))
    m = _PORT.match(port)
    if not m:
        raise NetlistError(f"'{ref}': '{port}' is not a port name", where)
    return comp, m.group(1), int(m.group(2)) if m.group(2) else None


def _port_ref(r: str, specs: dict[str, ComponentSpec], classes: dict[str, type[Component]],
              where: str, max_index: dict[tuple[str, str], int]) -> PortRef:
    """A port reference checked against its component's declarations (`max_index`
    collects the largest index of each port array)."""
    comp, port, idx = _parse_ref(r, specs, where)
    ports = classes[comp].port_decls()
    extra = {k: d for k, d in classes[comp].declarations.items()
             if isinstance(d, (TableInput, TableOutput))}
    allp = {**ports, **extra}
    if port not in allp:
        raise NetlistError(f"'{clip(r)}': {comp} ({specs[comp].type}) has no port "
                           f"'{clip(port)}'", where, "; ".join(filter(None, [
                               did_you_mean(port, set(allp)),
                               f"its ports: {', '.join(allp)}" if allp else
                               "it has no ports"])))
    decl = allp[port]
    is_array = (isinstance(decl, Port) and decl.size is not None) or (
        isinstance(decl, (RealInput, RealOutput)) and
        (isinstance(decl.size, str) or decl.size > 1))
    if is_array and idx is None:
        raise NetlistError(f"'{clip(r)}': {port} is an array of ports; write {port}[1], "
                           f"{port}[2], ...", where)
    if not is_array and idx is not None:
        raise NetlistError(f"'{clip(r)}': {port} is a single port, not an array", where)
    if idx is not None:
        top = MAX_PORTS if isinstance(decl, Port) else MAX_TABLE
        if idx < 1 or idx > top:
            raise NetlistError(f"'{clip(r)}': port arrays count from 1 to at most {top}",
                               where)
        if isinstance(decl, (RealInput, RealOutput)) and isinstance(decl.size, int) and \
                idx > decl.size:
            raise NetlistError(f"'{clip(r)}': {port} has {decl.size} elements", where)
        key = (comp, port)
        max_index[key] = max(max_index.get(key, 0), idx)
    return PortRef(comp, port, idx, decl)


def _port_kind(decl: Any) -> str:
    if isinstance(decl, Port):
        return decl.connector.kind
    return decl.kind


def build_graph(ex: Expanded, where: str | None = None
                ) -> tuple[nx.MultiGraph, dict[str, Component], list[Connection]]:
    """Check the connections, size port arrays, make the components; return the netlist
    graph (nodes: components, edges: connections), the components and the connections.
    `where` is the netlist's file:line, for what has no line of its own."""
    specs = ex.components
    if not specs:
        raise NetlistError("the netlist has no components", where,
                           "add components: with at least one entry")
    classes: dict[str, type[Component]] = {}
    for path, s in specs.items():
        cls = REGISTRY.get(s.type)
        if cls is None:
            raise NetlistError(f"unknown component type '{s.type}' (component {path})",
                               getattr(s, "type_where", s.where),
                               did_you_mean(s.type, set(REGISTRY)) or
                               "`cdasys components` lists the types")
        classes[path] = cls
    g = nx.MultiGraph()
    for path, s in specs.items():
        g.add_node(path, type=s.type, where=s.where)
    used: dict[str, str] = {}
    max_index: dict[tuple[str, str], int] = {}
    refs_all: list[list[PortRef]] = []
    for c in ex.connections:
        refs = [_port_ref(r, specs, classes, c.where, max_index) for r in c.ports]
        kinds = {_port_kind(x.decl) for x in refs}
        sig = {"real input", "real output"}
        tab = {"table input", "table output"}
        if not (len(kinds) == 1 and not kinds & (sig | tab)) and not kinds <= sig and \
                not kinds <= tab:
            raise NetlistError("ports of different kinds connected: " + ", ".join(
                f"{x.path} ({_port_kind(x.decl)})" for x in refs), c.where,
                "connect flanges to flanges, fluid ports to fluid ports, outputs to inputs")
        if kinds <= sig and sum(_port_kind(x.decl) == "real output" for x in refs) > 1:
            raise NetlistError("two outputs connected together: " + ", ".join(
                x.path for x in refs if _port_kind(x.decl) == "real output"), c.where)
        for x in refs:
            if x.path in used and _port_kind(x.decl) == "real input":
                raise NetlistError(f"input {x.path} is connected twice (also at "
                                   f"{used[x.path]})", c.where)
            used.setdefault(x.path, c.where)
        if len({x.path for x in refs}) < len(refs):
            raise NetlistError("a port is connected to itself", c.where)
        for a, b in zip(refs, refs[1:]):
            g.add_edge(a.comp, b.comp, ports=(a.path, b.path), where=c.where,
                       kind="signal" if kinds <= sig | tab else next(iter(kinds)))
        refs_all.append(refs)
    if not ex.connections and len(specs) > 1:
        first = next(iter(specs.values()))
        raise NetlistError("the netlist connects nothing: it has components but no "
                           "connections", first.where,
                           "add connections: - [a.port, b.port]")
    for r, w in ex.exposed:  # exposed ports of subsystems, used or not
        _port_ref(r, specs, classes, w, {})
    # components, with port arrays sized from the connections
    comps: dict[str, Component] = {}
    for path, s in specs.items():
        cls = classes[path]
        sizes: dict[str, int] = {}
        for k, d in cls.port_decls().items():
            if isinstance(d, Port) and isinstance(d.size, str):
                n = max_index.get((path, k), 0)
                if d.size in s.params:
                    continue
                sizes[d.size] = max(n, 1)
        comp = make_component(s, sizes)
        for k, d in cls.port_decls().items():
            if isinstance(d, Port) and d.size is not None:
                n = comp.port_size(k)
                if max_index.get((path, k), 0) > n:
                    raise NetlistError(f"{path}.{k}[{max_index[(path, k)]}] is connected but "
                                       f"{path} has {n} such ports", s.where)
            elif isinstance(d, (RealInput, RealOutput)) and isinstance(d.size, str):
                n = comp.signal_size(k)
                if max_index.get((path, k), 0) > n:
                    raise NetlistError(f"{path}.{k}[{max_index[(path, k)]}] is connected but "
                                       f"{path}.{k} has {n} elements ({d.size} = {n})",
                                       s.where)
        comps[path] = comp
    # unconnected ports that need a connection
    for path, comp in comps.items():
        for k, d in comp.port_decls().items():
            sig_vec = isinstance(d, (RealInput, RealOutput)) and comp.is_signal_vector(k)
            n = comp.signal_size(k) if sig_vec else comp.port_size(k)
            for i in range(1, n + 1):
                pp = f"{path}.{k}[{i}]" if (comp.is_port_array(k) or sig_vec) else \
                    f"{path}.{k}"
                if pp not in used and not getattr(d, "optional", False):
                    kind = _port_kind(d)
                    raise NetlistError(f"port {pp} ({kind}) is not connected",
                                       specs[path].where,
                                       "connect it under connections:" +
                                       (" or give the input a source" if kind == "real input"
                                        else ""))
        for k, d in comp.declarations.items():
            if isinstance(d, TableInput) and f"{path}.{k}" not in used:
                raise NetlistError(f"table input {path}.{k} is not connected",
                                   specs[path].where, "connect it to a sampled block's "
                                   "table output")
    conns = [Connection([x.path for x in refs], c.where)
             for refs, c in zip(refs_all, ex.connections)]
    return g, comps, conns

