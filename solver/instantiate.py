"""Compile step 1: instantiate, the components' variables as symbols and their equations
in them (with each component's unit check, step 0), into a FlatSystem."""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from cdasys.components import units as U
from cdasys.components.base import (
    Component,
    ComponentError,
    Held,
    Port,
    RealInput,
    RealOutput,
    SampledBlock,
    TableInput,
    TableOutput,
    table_size,
)

from .flat import Eq, FlatSystem, PortInfo, Var
from .unitcheck import _View, check_units
from .usercode import user_call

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
