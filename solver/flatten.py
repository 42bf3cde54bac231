"""Compile steps 1-4: check units, instantiate, connect, eliminate aliases, check balance.

Each step is a plain function of a FlatSystem (or of the components), so that a user can
run the pipeline one step at a time and look at what each produced:

    flat = instantiate(components)          # symbols and component equations
    connect(flat, connections)              # connection sets -> equations
    eliminate_aliases(flat)                 # a = b and a = -b removed
    check_balance(flat)                     # equations vs unknowns, per component
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import networkx as nx
import numpy as np
import pint

from cdasys.components import fn
from cdasys.components import units as U
from cdasys.components.base import (
    Component,
    ComponentError,
    Connector,
    EquationDimensionError,
    Held,
    Port,
    RealInput,
    RealOutput,
    SampledBlock,
    TableInput,
    TableOutput,
    table_size,
)
from cdasys.components.fluid.streams import M_FLOW_SMALL, inflow

from .flat import ConnectionSet, Eq, FlatSystem, Var
from .usercode import user_call


class CompileError(Exception):
    """A problem found while compiling a model; `where` names the component or file."""

    def __init__(self, message: str, where: str | None = None, hint: str | None = None):
        super().__init__(message)
        self.message, self.where, self.hint = message, where, hint

    def __str__(self) -> str:
        return self.message + (f" ({self.hint})" if self.hint else "")


class BalanceError(CompileError):
    """Too many or too few equations, or equations that cannot be matched to unknowns."""


@dataclass
class Connection:
    ports: list[str]
    where: str = ""  # "file.yaml:12"


@dataclass
class PortInfo:
    path: str
    component: str
    decl_name: str
    kind: str          # connector kind or "real input" ...
    role: str          # "acausal" | "input" | "output" | "table_out" | "table_in"
    connector: type[Connector] | None
    fields: dict[str, list[str]]  # field -> variable names
    optional: bool
    unit: str | None = None
    default: float | None = None


def split_port(ref: str) -> tuple[str, str]:
    """'cyl1.valve.port_a' -> ('cyl1.valve', 'port_a'); 'v.ports[2]' -> ('v', 'ports[2]')."""
    if "." not in ref:
        raise CompileError(f"'{ref}' is not of the form component.port")
    comp, port = ref.rsplit(".", 1)
    return comp, port


# ----------------------------------------------------------------------- 0. unit check


def _si_quantity(value: Any, unit_text: str) -> Any:
    if value is None:
        return None
    return U.Q_(np.asarray(value, dtype=float) if np.ndim(value) else float(value),
                U.base_unit(unit_text))


def check_units(comp: Component) -> None:
    """Evaluate a component's equations on pint quantities; every equation must have one
    dimension on both sides. Raises EquationDimensionError naming the equation."""
    values: dict[str, Any] = {}
    for k, d in comp.param_decls().items():
        v = comp.param.get(k)
        if d.kind in ("real", "array") and v is not None and not isinstance(v, str):
            values[k] = _si_quantity(v, comp.param_unit(k))
        else:
            values[k] = v
    for k, d in comp.declarations.items():
        if isinstance(d, Held):
            values[k] = U.Q_(float(d.start) or 1.0, U.base_unit(d.unit))
    for k, d in comp.var_decls().items():
        s = comp.start.get(k)
        if s is None:
            s = d.nominal if d.nominal is not None else 1.0
        mag = np.full(d.size, float(np.ravel(s)[0]) or 1.0) if d.size > 1 else (float(s) or 1.0)
        values[k] = U.Q_(mag, U.base_unit(d.unit))
    for k, d in comp.port_decls().items():
        if isinstance(d, Port):
            views = []
            for _ in range(comp.port_size(k)):
                fv = {}
                for fname, f in d.connector.fields.items():
                    mag = np.full(f.size, 0.5) if f.size > 1 else 1.0
                    fv[fname] = U.Q_(mag, U.base_unit(f.unit))
                views.append(_View(fv))
            values[k] = views if comp.is_port_array(k) else views[0]
        else:
            mag = np.ones(comp.signal_size(k)) if comp.is_signal_vector(k) else 1.0
            values[k] = U.Q_(mag, U.base_unit(comp.unit_of(d)))
    for k, d in comp.declarations.items():
        if isinstance(d, (TableInput, TableOutput)):
            values[k] = U.Q_(np.ones(table_size(comp, d)), U.base_unit(comp.unit_of(d)))
    src = type(comp)
    with np.errstate(all="ignore"):
        try:
            eqs = user_call(comp, "equations", comp.evaluate, values, "check")
        except (pint.DimensionalityError, fn.DimensionMismatch, pint.OffsetUnitCalculusError
                ) as exc:
            line, text = _find_line(sys.exc_info()[2], src)
            raise EquationDimensionError(
                f"{comp.name} ({src.__name__}): dimension error in equation at line {line} "
                f"`{text}`: {_pint_msg(exc)}", where=comp.name) from None
        for e in eqs:
            dl, dr = fn.dims(e.lhs), fn.dims(e.rhs)
            zero = _is_zero(e.lhs) or _is_zero(e.rhs)
            if not fn.dims_equal(dl, dr) and not zero:
                raise EquationDimensionError(
                    f"{comp.name} ({src.__name__}): the two sides of `{e.describe()}` "
                    f"(line {e.line}) differ in dimension: left [{_d(dl)}], right [{_d(dr)}]",
                    where=comp.name)


class _View:
    def __init__(self, values: dict[str, Any]):
        self.__dict__.update(values)


def _is_zero(x: Any) -> bool:
    return isinstance(x, (int, float)) and x == 0


def _d(d: Any) -> str:
    s = str(d)
    return "1" if s == "dimensionless" else s


def _pint_msg(exc: Exception) -> str:
    if isinstance(exc, pint.DimensionalityError):
        d1 = _d(exc.dim1) if str(exc.dim1) else "1"
        d2 = _d(exc.dim2) if str(exc.dim2) else "1"
        return f"cannot combine [{d1}] with [{d2}]"
    return str(exc).splitlines()[0]


def _find_line(tb: Any, cls: type) -> tuple[int, str]:
    """The line of the component's own source nearest the failure."""
    files = set()
    for c in cls.__mro__:
        mod = sys.modules.get(c.__module__)
        if mod is not None and getattr(mod, "__file__", None):
            files.add(mod.__file__)
    best = (0, "?")
    for frame in traceback.extract_tb(tb):
        if frame.filename in files:
            best = (frame.lineno or 0, (frame.line or "").strip())
    return best


# ----------------------------------------------------------------------- 1. instantiate


def _syms(name: str, size: int, vector: bool = False) -> tuple[ca.SX, list[str]]:
    if size == 1 and not vector:
        s = ca.SX.sym(name)
        return s, [name]
    names = [f"{name}[{i + 1}]" for i in range(size)]
    return ca.vertcat(*[ca.SX.sym(n) for n in names]), names


def _elements(x: Any) -> list[ca.SX]:
    return [x[i] for i in range(x.numel())]


def _start_of(comp: Component, name: str, decl: Any) -> tuple[np.ndarray, int]:
    """(start values, how it was given: 2 netlist start:, 1 start_values(), 0 default)."""
    hook = comp._starts
    if name in comp.start:
        s, given = comp.start[name], 2
    elif name in hook:
        s, given = hook[name], 1
    else:
        s = U.to_si(decl.start, decl.unit) if not isinstance(decl.start, str) else 0.0
        given = 0
    return np.broadcast_to(np.asarray(s, dtype=float), (decl.size,)).copy(), given


def instantiate(components: dict[str, Component], *, check: bool = True) -> FlatSystem:
    """Step 1: create the symbols of every component and evaluate its equations.

    Also records, for the balance check, how many equations each component gave and how
    many it owes (its variables, port potentials, outflowing streams and outputs)."""
    flat = FlatSystem()
    flat.ports = {}  # type: ignore[attr-defined]
    flat.local_balance = {}  # type: ignore[attr-defined]
    flat.blocks = {}  # type: ignore[attr-defined]
    for path, comp in components.items():
        if check:
            check_units(comp)
        flat.components[path] = comp
        _instantiate_one(flat, path, comp)
    flat.steps.append("instantiate")
    return flat


def _instantiate_one(flat: FlatSystem, path: str, comp: Component) -> None:
    tname = type(comp).__name__
    is_block = isinstance(comp, SampledBlock)
    values: dict[str, Any] = {}
    comp._starts = user_call(comp, "start_values", comp.start_values)  # type: ignore
    for k, d in comp.param_decls().items():
        v = comp.param.get(k)
        if d.kind in ("real", "array") and not d.structural and v is not None \
                and not isinstance(v, str):
            arr = np.asarray(v, dtype=float)
            sym, names = _syms(f"{path}.{k}", arr.size if arr.ndim else 1)
            for n, s, val in zip(names, _elements(sym), np.ravel(arr)):
                flat.add_var(Var(n, s, comp.param_unit(k), "param", path, value=float(val),
                                 description=d.description))
            values[k] = sym
        else:
            values[k] = v
    owed = 0
    owed_names: list[str] = []
    exact = set(comp.exact_accounts())
    for k, d in comp.var_decls().items():
        sym, names = _syms(f"{path}.{k}", d.size)
        start, given = _start_of(comp, k, d)
        nominal = d.nominal if d.nominal is not None else None
        for n, s, st in zip(names, _elements(sym), start):
            nom = abs(nominal) if nominal else (abs(st) if st else 1.0)
            flat.add_var(Var(n, s, d.unit, "var", path, start=float(st), nominal=nom,
                             description=d.description, min=d.min, max=d.max,
                             start_given=given, exact=k in exact))
        values[k] = sym
        owed += d.size
        owed_names += names
    for k, d in comp.declarations.items():
        if isinstance(d, Held):
            n = f"{path}.{k}"
            st = comp._starts.get(k, U.to_si(d.start, d.unit))  # type: ignore[attr-defined]
            sym = ca.SX.sym(n)
            flat.add_var(Var(n, sym, d.unit, "held", path, start=float(st), value=float(st),
                             description=d.description))
            values[k] = sym
    for k, d in comp.port_decls().items():
        n_inst = comp.port_size(k)
        if isinstance(d, Port):
            views = []
            for i in range(n_inst):
                ppath = f"{path}.{k}[{i + 1}]" if comp.is_port_array(k) else f"{path}.{k}"
                fvals, fnames = {}, {}
                for fname, f in d.connector.fields.items():
                    sym, names = _syms(f"{ppath}.{fname}", f.size)
                    for n, s in zip(names, _elements(sym)):
                        st = {"Pa": 1e5, "J/kg": 3e5, "K": 300.0}.get(f.unit, 0.0)
                        flat.add_var(Var(n, s, f.unit, f.role, path, start=st,
                                         nominal=abs(st) or 1.0, port=ppath, field=fname,
                                         description=f.description))
                    fvals[fname] = sym
                    fnames[fname] = names
                    if f.role in ("potential", "stream"):
                        owed += f.size
                        owed_names += names
                flat.ports[ppath] = PortInfo(ppath, path, k, d.connector.kind, "acausal",
                                             d.connector, fnames, d.optional)
                views.append(_View(fvals))
            values[k] = views if comp.is_port_array(k) else views[0]
        elif isinstance(d, RealInput):
            ppath = f"{path}.{k}"
            sym, names = _syms(ppath, comp.signal_size(k), comp.is_signal_vector(k))
            unit = comp.unit_of(d)
            for n, s in zip(names, _elements(sym)):
                flat.add_var(Var(n, s, unit, "input", path, description=d.description))
            # a vector signal is an array of scalar signal ports: name[1], name[2], ...
            for n in names:
                flat.ports[n] = PortInfo(n, path, k, "real input", "input", None, {"y": [n]},
                                         d.optional, unit, d.default)
            values[k] = sym
        elif isinstance(d, RealOutput):
            ppath = f"{path}.{k}"
            sym, names = _syms(ppath, comp.signal_size(k), comp.is_signal_vector(k))
            unit = comp.unit_of(d)
            kind = "discrete" if is_block else "output"
            init = user_call(comp, "initial_outputs", comp.initial_outputs) if is_block \
                else {}
            for j, (n, s) in enumerate(zip(names, _elements(sym))):
                st = float(np.ravel(init.get(k, 0.0))[min(j, np.size(init.get(k, 0.0)) - 1)])
                flat.add_var(Var(n, s, unit, kind, path, start=st, value=st,
                                 description=d.description))
            if is_block:
                flat.discrete[ppath] = names
            else:
                owed += len(names)
                owed_names += names
            for n in names:
                flat.ports[n] = PortInfo(n, path, k, "real output", "output", None,
                                         {"y": [n]}, True, unit)
            values[k] = sym
    for k, d in comp.declarations.items():
        if isinstance(d, TableInput):
            ppath = f"{path}.{k}"
            n = table_size(comp, d)
            sym, names = _syms(ppath, n)
            for nm, s in zip(names, _elements(sym)):
                flat.add_var(Var(nm, s, comp.unit_of(d), "table", path, value=0.0,
                                 description=d.description))
            flat.ports[ppath] = PortInfo(ppath, path, k, "table", "table_in", None,
                                         {"y": names}, False, comp.unit_of(d))
            values[k] = sym
        elif isinstance(d, TableOutput):
            ppath = f"{path}.{k}"
            flat.ports[ppath] = PortInfo(ppath, path, k, "table", "table_out", None, {},
                                         True, comp.unit_of(d))
            values[k] = None
    if is_block:
        flat.blocks[path] = comp

    by_name = {v.sym.name(): v for v in flat.vars.values() if v.component == path}

    def der_fn(x: Any) -> Any:
        out = []
        for e in _elements(ca.SX(x)):
            if not e.is_symbolic() or e.name() not in by_name:
                raise ComponentError(f"{path} ({tname}): der() of something that is not a "
                                     f"variable of this component", where=path)
            v = by_name[e.name()]
            if v.kind == "param":
                out.append(ca.SX(0))
                continue
            dn = flat.der_of.get(v.name)
            if dn is None:
                dn = f"der({v.name})"
                unit = f"({v.unit})/s" if v.unit not in ("1", "") else "1/s"
                flat.add_var(Var(dn, ca.SX.sym(dn), unit, "der", path, base=v.name,
                                 nominal=v.nominal, description=f"derivative of {v.name}"))
                flat.der_of[v.name] = dn
            out.append(flat.vars[dn].sym)
        return out[0] if len(out) == 1 else ca.vertcat(*out)

    def instream_fn(x: Any) -> Any:
        out = []
        for e in _elements(ca.SX(x)):
            v = by_name.get(e.name()) if e.is_symbolic() else None
            if v is None or v.kind != "stream":
                raise ComponentError(f"{path} ({tname}): inStream() of something that is not "
                                     f"a stream variable of a port of this component",
                                     where=path)
            n = f"inStream({v.name})"
            if n not in flat.vars:
                flat.add_var(Var(n, ca.SX.sym(n), v.unit, "instream", path, port=v.port,
                                 field=v.name, start=v.start, nominal=v.nominal,
                                 description=f"stream flowing in through {v.port}"))
            out.append(flat.vars[n].sym)
        return out[0] if len(out) == 1 else ca.vertcat(*out)

    eqs = user_call(comp, "equations", comp.evaluate, values, "build", der_fn, instream_fn,
                    flat.time)
    count = 0
    for e in eqs:
        lhs, rhs = ca.SX(e.lhs), ca.SX(e.rhs)
        if lhs.numel() != rhs.numel() and min(lhs.numel(), rhs.numel()) != 1:
            raise ComponentError(f"{path} ({tname}): the sides of `{e.describe()}` (line "
                                 f"{e.line}) have sizes {lhs.numel()} and {rhs.numel()}",
                                 where=path)
        res = lhs - rhs
        n = res.numel()
        for i in range(n):
            tag = f" [{i + 1}]" if n > 1 else ""
            flat.eqs.append(Eq(res[i], f"{path} ({tname}): {e.describe()}{tag}", path))
        count += n
    flat.local_balance[path] = (count, owed, owed_names)


# ----------------------------------------------------------------------- 2. connect


def connect(flat: FlatSystem, connections: Iterable[Connection], *,
            m_flow_small: float = M_FLOW_SMALL) -> FlatSystem:
    """Step 2: connection sets -> equations.

    Ports joined directly or through other ports form one connection set (networkx
    connected components). For each set: potentials equal, flows sum to zero, and every
    inStream() is the mixture of what the ports let out, weighted by their smooth outflow
    parts (Modelica's stream connector semantics away from zero flow, and exactly
    conservative at every flow: components/fluid/streams.py; with two ports it is
    exactly the other port's outflow). An optional port left alone gets zero flow;
    inStream() of a port alone is its own outflow. Signals: each input equals the one
    output of its set."""
    g = nx.Graph()
    g.add_nodes_from(flat.ports)
    where: dict[frozenset[str], str] = {}
    for c in connections:
        for a, b in zip(c.ports, c.ports[1:]):
            for r in (a, b):
                if r not in flat.ports:
                    raise CompileError(f"unknown port '{r}'", where=c.where)
            g.add_edge(a, b)
            where.setdefault(frozenset((a, b)), c.where)
    for nodes in nx.connected_components(g):
        members = sorted(nodes, key=_port_order(flat))
        infos = [flat.ports[m] for m in members]
        sub = g.subgraph(nodes)
        w = next((where[frozenset(e)] for e in sub.edges), "")
        roles = {i.role for i in infos}
        kinds = {i.kind for i in infos if i.role == "acausal"}
        if len(kinds) > 1 or ("acausal" in roles and len(roles) > 1):
            raise CompileError("ports of different kinds connected: " + ", ".join(
                f"{i.path} ({i.kind})" for i in infos), where=w)
        flat.sets.append(ConnectionSet(members, infos[0].kind, w))
        if "acausal" in roles:
            _connect_acausal(flat, infos, w, m_flow_small)
        elif roles & {"table_in", "table_out"}:
            _connect_tables(flat, infos, w)
        else:
            _connect_signals(flat, infos, w)
    flat.steps.append("connect")
    return flat


def _port_order(flat: FlatSystem) -> Any:
    order = {p: i for i, p in enumerate(flat.ports)}
    return lambda p: order[p]


def _connect_acausal(flat: FlatSystem, infos: list[PortInfo], where: str, eps: float) -> None:
    conn = infos[0].connector
    assert conn is not None
    setname = "{" + ", ".join(i.path for i in infos) + "}"
    if len(infos) == 1 and not infos[0].optional:
        raise CompileError(f"port {infos[0].path} ({infos[0].kind}) is not connected",
                           where=infos[0].component, hint="connect it in the netlist")
    V = flat.vars
    for fname, f in conn.fields.items():
        for k in range(f.size):
            names = [i.fields[fname][k] for i in infos]
            if f.role == "potential":
                for n in names[1:]:
                    flat.eqs.append(Eq(V[n].sym - V[names[0]].sym,
                                       f"connection {setname}: {names[0]} = {n}", None,
                                       "connection"))
            elif f.role == "flow":
                origin = (f"connection {setname}: sum of {fname} = 0" if len(infos) > 1 else
                          f"unconnected {infos[0].path}: {fname} = 0")
                flat.eqs.append(Eq(sum((V[n].sym for n in names), ca.SX(0)), origin,
                                   None, "connection" if len(infos) > 1 else "default"))
    streams = [(fn_, f) for fn_, f in conn.fields.items() if f.role == "stream"]
    if not streams:
        return
    flows = [fn_ for fn_, f in conn.fields.items() if f.role == "flow"]
    for i, info in enumerate(infos):
        for fname, f in streams:
            for k in range(f.size):
                own = info.fields[fname][k]
                ins = f"inStream({own})"
                if ins not in V:
                    continue
                others = [j for j in range(len(infos)) if j != i]
                if not others:
                    rhs = V[own].sym
                    desc = f"unconnected {info.path}: inStream = own outflow"
                elif len(others) == 1:
                    rhs = V[infos[others[0]].fields[fname][k]].sym
                    desc = f"connection {setname}: {ins} = {infos[others[0]].fields[fname][k]}"
                else:
                    # the mixture of what all ports of the set let out, weighted by their
                    # smooth outflow parts; the port's own (near-zero) outflow included,
                    # so the set conserves exactly (components/fluid/streams.py)
                    wsum, num = ca.SX(0), ca.SX(0)
                    for j in range(len(infos)):
                        mf = V[infos[j].fields[flows[0]][0]].sym
                        wj = inflow(-mf)
                        wsum += wj
                        num += wj * V[infos[j].fields[fname][k]].sym
                    rhs = num / wsum
                    desc = f"connection {setname}: mixing for {ins}"
                flat.eqs.append(Eq(V[ins].sym - rhs, desc, None, "connection"))


def _connect_signals(flat: FlatSystem, infos: list[PortInfo], where: str) -> None:
    V = flat.vars
    sources = [i for i in infos if i.role == "output"]
    sinks = [i for i in infos if i.role == "input"]
    if len(sources) > 1:
        raise CompileError("outputs connected together: " + ", ".join(i.path for i in sources),
                           where=where, hint="an input may take one output")
    if not sources:
        for s in sinks:
            if s.default is not None:
                for n in s.fields["y"]:
                    flat.eqs.append(Eq(V[n].sym - s.default,
                                       f"unconnected input {s.path} = default {s.default}",
                                       None, "default"))
            elif len(infos) > 1:
                raise CompileError("inputs connected without an output: " +
                                   ", ".join(i.path for i in infos), where=where)
            elif not s.optional:
                raise CompileError(f"input {s.path} is not connected", where=s.component,
                                   hint="connect it to an output or a source block")
        return
    src = sources[0]
    for s in sinks:
        if not U.same_dimension(src.unit or "1", s.unit or "1"):
            raise CompileError(f"{src.path} [{src.unit}] connected to {s.path} [{s.unit}]: "
                               "units of different dimensions", where=where)
        if len(src.fields["y"]) != len(s.fields["y"]):
            raise CompileError(f"{src.path} and {s.path} have different sizes", where=where)
        for a, b in zip(s.fields["y"], src.fields["y"]):
            flat.eqs.append(Eq(V[a].sym - V[b].sym, f"connection {src.path} -> {s.path}",
                               None, "connection"))


def _connect_tables(flat: FlatSystem, infos: list[PortInfo], where: str) -> None:
    outs = [i for i in infos if i.role == "table_out"]
    ins = [i for i in infos if i.role == "table_in"]
    if len(outs) != 1 or len(ins) + len(outs) != len(infos):
        raise CompileError("a table input needs exactly one table output: " +
                           ", ".join(i.path for i in infos), where=where)
    flat.tables[outs[0].path] = [n for i in ins for n in i.fields["y"]]


# ----------------------------------------------------------------------- 3. aliases


_PREF = {"var": 0, "output": 1, "potential": 2, "input": 3, "flow": 4, "stream": 5,
         "instream": 6}


def eliminate_aliases(flat: FlatSystem) -> FlatSystem:
    """Step 3: remove equations a = b and a = -b between unknowns by substitution.

    Each class of aliases keeps one variable (a state if it holds one, else a
    component's own variable before a port field); the others are recorded in
    `flat.aliases` as (sign, kept variable) and come back in the results. When two
    states are aliases (a speed sensor on an inertia: both differentiate the angle),
    their derivatives are aliases too and one state remains."""
    V = flat.vars
    by_sym = flat.by_sym()
    parent: dict[str, tuple[float, str]] = {}

    def find(n: str) -> tuple[float, str]:
        s = 1.0
        while n in parent:
            sg, p = parent[n]
            s *= sg
            n = p
        return s, n

    state_of: dict[str, str] = {}  # class root -> a state variable of the class

    def merge(a: str, b: str, sign: float) -> bool:
        """Record a = sign*b; False if a and b are already in one class."""
        sa, ra = find(a)
        sb, rb = find(b)
        if ra == rb:
            return False
        rel = sign * sb / sa  # ra = rel * rb
        st_a = state_of.get(ra, ra if ra in flat.der_of else None)
        st_b = state_of.get(rb, rb if rb in flat.der_of else None)
        if st_a and not st_b:
            keep_a = True
        elif st_b and not st_a:
            keep_a = False
        else:
            key = lambda n: (V[n].kind != "der", _PREF.get(V[n].kind, 9),  # noqa: E731
                             n.count("."), len(n), n)
            keep_a = key(ra) <= key(rb)
        if keep_a:
            parent[rb] = (1.0 / rel, ra)
            root = ra
        else:
            parent[ra] = (rel, rb)
            root = rb
        st = st_a or st_b
        if st:
            state_of[root] = st
        if st_a and st_b:
            # both classes hold a state: their derivatives are aliases as well
            s1, _ = find(st_a)
            s2, _ = find(st_b)
            queue.append((flat.der_of[st_a], flat.der_of[st_b], s1 / s2))
        return True

    queue: list[tuple[str, str, float]] = []
    keep: list[Eq] = []
    for e in flat.eqs:
        pair = _alias_pair(e.res, by_sym)
        if pair is None or not merge(*pair):
            keep.append(e)
        while queue:
            merge(*queue.pop())
    if not parent:
        flat.steps.append("eliminate_aliases")
        return flat
    olds, news = [], []
    for n in parent:
        s, r = find(n)
        flat.aliases[n] = (s, r)
        olds.append(V[n].sym)
        news.append(s * V[r].sym)
        # the kept variable takes a start value given for one of its aliases
        if int(V[n].start_given) > int(V[r].start_given):
            V[r].start = s * V[n].start
            V[r].start_given = V[n].start_given
    res = ca.vertcat(*[e.res for e in keep]) if keep else ca.SX(0, 1)
    res = ca.substitute([res], [ca.vertcat(*olds)], [ca.vertcat(*news)])[0]
    for i, e in enumerate(keep):
        e.res = res[i]
    flat.eqs = keep
    for n in list(flat.der_of):
        if n in flat.aliases:
            del flat.der_of[n]
    flat.steps.append("eliminate_aliases")
    return flat


def _alias_pair(res: ca.SX, by_sym: dict[str, Var]) -> tuple[str, str, float] | None:
    """(a, b, sign) if res is a - b (sign +1) or a + b (sign -1) of two unknowns."""
    r = res
    if r.is_op(ca.OP_NEG):  # -(a - b) and -(a + b) give the same alias
        r = r.dep(0)
    if not (r.is_op(ca.OP_SUB) or r.is_op(ca.OP_ADD)):
        return None
    a, b = r.dep(0), r.dep(1)
    if not (a.is_symbolic() and b.is_symbolic()):
        return None
    va, vb = by_sym.get(a.name()), by_sym.get(b.name())
    if va is None or vb is None:
        return None
    ok = {"var", "potential", "flow", "stream", "instream", "input", "output"}
    if va.kind not in ok or vb.kind not in ok:
        return None
    if va.name == vb.name:
        return None
    return va.name, vb.name, (1.0 if r.is_op(ca.OP_SUB) else -1.0)


# ----------------------------------------------------------------------- 4. balance


def check_balance(flat: FlatSystem) -> FlatSystem:
    """Step 4: equations against unknowns, first per component (Modelica's local balance:
    a component owes one equation per own variable, port potential, outflowing stream and
    output), then for the whole system."""
    for path, (n_eq, owed, names) in flat.local_balance.items():  # type: ignore[attr-defined]
        if n_eq != owed:
            comp = flat.components[path]
            tname = type(comp).__name__
            if n_eq < owed:
                msg = (f"{path} ({tname}) has {n_eq} equations for {owed} unknowns "
                       f"({', '.join(_short(names, path))}): "
                       f"{owed - n_eq} equation(s) missing")
            else:
                msg = (f"{path} ({tname}) has {n_eq} equations for {owed} unknowns "
                       f"({', '.join(_short(names, path))}): {n_eq - owed} equation(s) "
                       "too many")
            raise BalanceError(msg, where=path)
    unknowns = [v for v in flat.unknowns() if v.name not in flat.der_of]
    n_eq, n_unk = len(flat.eqs), len(unknowns)
    if n_eq != n_unk:
        raise BalanceError(f"the system has {n_eq} equations for {n_unk} unknowns",
                           hint="see the connection sets of signals and sampled blocks")
    flat.steps.append("check_balance")
    return flat


def _short(names: list[str], path: str) -> list[str]:
    return [n[len(path) + 1:] if n.startswith(path + ".") else n for n in names]
