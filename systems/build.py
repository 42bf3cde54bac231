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
import numpy as np
import pint

import cdasys.components  # noqa: F401  (registers the library)
from cdasys.components import units as U
from cdasys.components.base import (
    REGISTRY,
    Component,
    ComponentError,
    Parameter,
    Port,
    RealInput,
    RealOutput,
    TableInput,
    TableOutput,
)
from cdasys.solver.flatten import Connection

from .netlist import ComponentSpec, Expanded, did_you_mean
from .yamlio import NetlistError

_PORT = re.compile(r"^([A-Za-z_]\w*)(?:\[(\d+)\])?$")


def load_library(path: Path, where: str) -> None:
    """Import a Python file of user components (its classes register themselves)."""
    if not path.exists():
        raise NetlistError(f"library file not found: {path}", where)
    name = "cdasys_user_" + re.sub(r"\W", "_", str(path.resolve()))
    if name in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise NetlistError(f"cannot import {path}", where)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except ComponentError as exc:
        del sys.modules[name]
        raise NetlistError(str(exc), where) from None
    except Exception as exc:  # a user's file: report, do not crash
        del sys.modules[name]
        raise NetlistError(f"error importing {path.name}: {type(exc).__name__}: {exc}",
                           where) from None


# ----------------------------------------------------------------------- values


def _unit_text(q: Any, where: str) -> tuple[Any, str]:
    if isinstance(q, pint.Quantity):
        return q.magnitude, f"{q.units:~}" if str(q.units) != "dimensionless" else "1"
    try:
        return U.parse_quantity(q)
    except U.UnitError as exc:
        raise NetlistError(str(exc), where) from None


def convert_value(comp: str, tname: str, pname: str, decl: Parameter, value: Any,
                  where: str, expected: str) -> Any:
    """One parameter value from the netlist, in SI, after every check."""
    label = f"{comp} ({tname}), parameter {pname}"
    if decl.kind == "str":
        if isinstance(value, bool):
            raise NetlistError(f"{label}: expected text, got {value!r}", where,
                               "YAML reads on/off/yes/no as true/false: quote the text")
        if not isinstance(value, str):
            raise NetlistError(f"{label}: expected text, got {value!r}", where)
        if decl.choices and value not in decl.choices:
            raise NetlistError(f"{label}: '{value}' is not one of {', '.join(decl.choices)}",
                               where, did_you_mean(value, set(decl.choices)))
        return value
    if decl.kind == "bool":
        if not isinstance(value, bool):
            raise NetlistError(f"{label}: expected true or false, got {value!r}", where)
        return value
    if decl.kind == "int":
        if isinstance(value, bool) or not isinstance(value, (int, str)) or \
                (isinstance(value, str) and not value.strip().isdigit()):
            raise NetlistError(f"{label}: expected a whole number, got {value!r}", where)
        return int(value)
    if value is None:
        raise NetlistError(f"{label}: no value given", where,
                           f"write a number with a unit, e.g. '1 {U.pretty(expected)}'")
    if isinstance(value, bool):
        raise NetlistError(f"{label}: expected a number in {U.pretty(expected)}, got {value}",
                           where)
    mag, unit = _unit_text(value, where)
    if decl.kind == "real" and np.ndim(mag) != 0:
        raise NetlistError(f"{label}: expected one number, got a list", where)
    if not U.same_dimension(unit, expected):
        exp_dim = U.dimensionality(expected)
        got_dim = U.dimensionality(unit)
        hint = (f"write e.g. '{_fmt(mag)} {U.pretty(expected)}'" if unit == "1" else
                f"expected {_dims(exp_dim)}, got {_dims(got_dim)}")
        raise NetlistError(f"{label} must be in {U.pretty(expected)}, not "
                           f"'{_fmt(mag)} {U.pretty(unit)}'", where, hint)
    si = U.to_si(mag, unit)
    arr = np.atleast_1d(si)
    if not np.all(np.isfinite(arr[~np.isinf(arr)])):
        raise NetlistError(f"{label}: not a finite number", where)
    lo, hi = decl.min, decl.max
    if lo is not None:
        bad = arr < lo if decl.min_inclusive else arr <= lo
        if np.any(bad):
            rel = ">=" if decl.min_inclusive else ">"
            raise NetlistError(f"{label} must be {rel} {_fmt(lo)} {U.pretty(expected)}, got "
                               f"{_fmt(mag)} {U.pretty(unit)}", where)
    if hi is not None and np.any(arr > hi):
        raise NetlistError(f"{label} must be <= {hi}, got {_fmt(mag)} {U.pretty(unit)}",
                           where)
    return si


def _fmt(m: Any) -> str:
    return (f"{m:g}" if np.ndim(m) == 0 else "[" + ", ".join(f"{x:g}" for x in m) + "]")


def _dims(d: Any) -> str:
    s = str(d)
    return "1" if s == "dimensionless" else s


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
                _, u = _unit_text(v, w)
                values[up] = u
    for k, d in port_sizes.items():
        if k not in values and k not in spec.params:
            values[k] = d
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
        comp = cls(spec.path, values)
    except ComponentError as exc:
        raise NetlistError(str(exc), spec.where) from None
    # start values
    vdecls = cls.var_decls()
    for k, (v, w) in spec.start.items():
        if k not in vdecls:
            raise NetlistError(f"{spec.path} ({spec.type}) has no variable '{k}' to start",
                               w, did_you_mean(k, set(vdecls)) or
                               f"its variables: {', '.join(vdecls)}")
        vd = vdecls[k]
        mag, u = _unit_text(v, w)
        if not U.same_dimension(u, vd.unit):
            raise NetlistError(f"{spec.path}.{k}: start value must be in {U.pretty(vd.unit)}"
                               f", not '{_fmt(mag)} {U.pretty(u)}'", w)
        comp.start[k] = U.to_si(mag, u)
    try:
        comp.check_parameters()
    except (ValueError, ComponentError) as exc:
        raise NetlistError(f"{spec.path} ({spec.type}): {exc}", spec.where) from None
    return comp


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


def _port_kind(decl: Any) -> str:
    if isinstance(decl, Port):
        return decl.connector.kind
    return decl.kind


def build_graph(ex: Expanded) -> tuple[nx.MultiGraph, dict[str, Component], list[Connection]]:
    """Check the connections, size port arrays, make the components; return the netlist
    graph (nodes: components, edges: connections), the components and the connections."""
    specs = ex.components
    if not specs:
        raise NetlistError("the netlist has no components", None,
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
        refs = []
        for r in c.ports:
            comp, port, idx = _parse_ref(r, specs, c.where)
            ports = classes[comp].port_decls()
            extra = {k: d for k, d in classes[comp].declarations.items()
                     if isinstance(d, (TableInput, TableOutput))}
            allp = {**ports, **extra}
            if port not in allp:
                raise NetlistError(f"'{r}': {comp} ({specs[comp].type}) has no port '{port}'",
                                   c.where, "; ".join(filter(None, [
                                       did_you_mean(port, set(allp)),
                                       f"its ports: {', '.join(allp)}"])))
            decl = allp[port]
            is_array = (isinstance(decl, Port) and decl.size is not None) or (
                isinstance(decl, (RealInput, RealOutput)) and
                (isinstance(decl.size, str) or decl.size > 1))
            if is_array and idx is None:
                raise NetlistError(f"'{r}': {port} is an array of ports; write {port}[1], "
                                   f"{port}[2], ...", c.where)
            if not is_array and idx is not None:
                raise NetlistError(f"'{r}': {port} is a single port, not an array", c.where)
            if idx is not None:
                if idx < 1:
                    raise NetlistError(f"'{r}': port arrays count from 1", c.where)
                if isinstance(decl, (RealInput, RealOutput)) and \
                        isinstance(decl.size, int) and idx > decl.size:
                    raise NetlistError(f"'{r}': {port} has {decl.size} elements", c.where)
                key = (comp, port)
                max_index[key] = max(max_index.get(key, 0), idx)
            refs.append(PortRef(comp, port, idx, decl))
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
                           "connections", first.where.rsplit(":", 1)[0],
                           "add connections: - [a.port, b.port]")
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

