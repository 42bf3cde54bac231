"""Checks of a model's structure that the compile steps cannot make alone, in the
user's terms (which components, which node, which start value).

- `explain_failure`: when matching or index reduction fails, look for the two causes
  users meet most and say them: a node whose potential nothing determines while its
  flows are all prescribed (two torque sources on a massless node), and a circuit with
  no reference potential (no Ground).
- `check_compiled`: on a compiled model, at the values of its parameters and its start
  values: a linear block (an algebraic loop solved symbolically) whose matrix is
  singular, with the loop's components named; and the netlist's start values that the
  initial state does not honour: an error when two of them contradict each other, a
  warning when one is simply not used (the variable is not a state).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import networkx as nx
import numpy as np

from cdasys.components.base import Component

from .flat import KNOWN_KINDS, FlatSystem
from .flatten import (
    BalanceError,
    CompileError,
    Connection,
    connect,
    eliminate_aliases,
    instantiate,
)
from .pipeline import Compiled

#: relative size of the smallest singular value below which a block is singular
RANK_TOL = 1e-10


@dataclass
class Note:
    """A warning about a model that compiles: its text and the component (or file:line)
    it is about."""

    message: str
    where: str | None


def _type(flat: FlatSystem, path: str | None) -> str:
    c = flat.components.get(path) if path else None
    return f"{path} ({type(c).__name__})" if c is not None else str(path)


# ----------------------------------------------------------------------- failures


def explain_failure(components: dict[str, Component], connections: list[Connection],
                    exc: Exception) -> CompileError | None:
    """A clearer error for a structurally singular system, or None to keep `exc`."""
    if not isinstance(exc, BalanceError) or "equations for" in str(exc):
        return None
    try:
        flat = instantiate(components, check=False)
        connect(flat, connections)
        eliminate_aliases(flat)
    except (CompileError, ValueError):
        return None
    return _floating_node(flat) or _no_reference(flat)


def _occurring(flat: FlatSystem) -> set[str]:
    names: set[str] = set()
    for e in flat.eqs:
        names.update(s.name() for s in ca.symvar(e.res))
    return names


def _root(flat: FlatSystem, n: str) -> str:
    return flat.aliases[n][1] if n in flat.aliases else n


def _floating_node(flat: FlatSystem) -> CompileError | None:
    """A connection set whose potential occurs in no equation: nothing there has inertia
    or fixes it, and its flows are prescribed by the components around it."""
    seen = _occurring(flat)
    for cs in flat.sets:
        infos = [flat.ports[p] for p in cs.ports]  # type: ignore[attr-defined]
        conn = infos[0].connector
        if conn is None:
            continue
        pots = [f for f, d in conn.fields.items() if d.role == "potential"]
        flows = [f for f, d in conn.fields.items() if d.role == "flow"]
        if not pots or not flows:
            continue
        v = _root(flat, infos[0].fields[pots[0]][0])
        if flat.vars[v].kind in KNOWN_KINDS or v in seen or v in flat.der_of:
            continue
        comps = sorted({i.component for i in infos}, key=list(flat.components).index)
        names = ", ".join(_type(flat, c) for c in comps)
        node = "{" + ", ".join(cs.ports) + "}"
        return BalanceError(
            f"nothing determines the {pots[0]} of the node {node}: no component there has "
            f"inertia or fixes it, and its {flows[0]} is prescribed by {names}, so the "
            f"balance of {flows[0]} at the node cannot hold",
            where=cs.where or comps[0],
            hint="connect a component with inertia (e.g. an Inertia) to the node, or drive "
                 "it from one source less")
    return None


def _fixes_potential(flat: FlatSystem, path: str, pots: set[str]) -> bool:
    """Does one of the component's equations set a potential of its ports alone (a
    Ground's p.v = 0, a Fixed flange's phi = phi0)?"""
    for e in flat.eqs:
        if e.component != path:
            continue
        unk = {_root(flat, s.name()) for s in ca.symvar(e.res)
               if flat.vars.get(s.name()) is not None and
               flat.vars[s.name()].kind not in KNOWN_KINDS}
        if len(unk) == 1 and unk <= pots:
            return True
    return False


def _no_reference(flat: FlatSystem) -> CompileError | None:
    """A group of components joined through ports whose potentials have no reference:
    no state among them and no component that fixes one (a circuit without Ground)."""
    g = nx.Graph()
    pot_of: dict[str, set[str]] = {}
    for cs in flat.sets:
        infos = [flat.ports[p] for p in cs.ports]  # type: ignore[attr-defined]
        conn = infos[0].connector
        if conn is None or not any(d.role == "flow" for d in conn.fields.values()):
            continue
        pots = [f for f, d in conn.fields.items() if d.role == "potential"]
        comps = [i.component for i in infos]
        g.add_nodes_from(comps)
        g.add_edges_from(zip(comps, comps[1:]))
        for i in infos:
            pot_of.setdefault(i.component, set()).update(
                _root(flat, n) for f in pots for n in i.fields[f])
        g.graph.setdefault("kind", {})[comps[0]] = infos[0].kind
    for group in nx.connected_components(g):
        pots = set().union(*(pot_of.get(c, set()) for c in group))
        if not pots or any(p in flat.der_of for p in pots):
            continue
        if any(_fixes_potential(flat, c, pots) for c in group):
            continue
        order = sorted(group, key=list(flat.components).index)
        kind = next((flat.ports[p].kind for p in flat.ports  # type: ignore[attr-defined]
                     if flat.ports[p].component in group and  # type: ignore[attr-defined]
                     flat.ports[p].connector is not None), "port")  # type: ignore
        hint = (f"connect a Ground to one of the pins, e.g. [{order[0]}.n, ground.p]"
                if kind == "electrical pin" else
                "connect them to the rest of the model, or hold one port with a component "
                "that fixes it (e.g. Fixed)")
        return BalanceError(
            f"the {kind}s of {', '.join(_type(flat, c) for c in order[:6])} have no "
            "reference potential: every equation there holds only differences, so the "
            "potentials are not determined", where=order[0], hint=hint)
    return None


# ----------------------------------------------------------------------- compiled


def _start_values(comp: Compiled, names: list[str]) -> tuple[dict[str, float],
                                                            dict[str, set[str]]]:
    """Initial values of the variables `names` from the DAE's start point, and the
    states and algebraics each depends on."""
    dae = comp.dae
    idx = {n: i for i, n in enumerate(dae.names)}
    names = [n for n in dict.fromkeys(names) if n in idx]
    if not names:
        return {}, {}
    exprs = ca.vertcat(*[dae.exprs[idx[n]] for n in names])
    f = ca.Function("start", [dae.xs, dae.zs, dae.ps, dae.ds, dae.t], [exprs])
    with np.errstate(all="ignore"):
        vals = np.array(f(dae.x0, dae.z0, dae.p0, dae.d0, 0.0)).ravel()
    xz = set(dae.x) | set(dae.z)
    deps = {n: {s.name() for s in ca.symvar(dae.exprs[idx[n]])} & xz for n in names}
    return dict(zip(names, vals.tolist())), deps


def _singular_blocks(comp: Compiled) -> None:
    """A linear block whose matrix is singular at the parameter and start values."""
    flat = comp.flat
    V = flat.vars
    varying = []
    for blk in comp.blocks:
        if len(blk.vars) > 16:
            continue
        syms = ca.vertcat(*[V[n].sym for n in blk.vars])
        A = ca.jacobian(ca.vertcat(*[flat.eqs[i].res for i in blk.eqs]), syms)
        if A.is_constant():
            _check_rank(comp, blk, np.array(ca.DM(A)), False)
        elif not ca.depends_on(A, syms):  # nonlinear blocks are torn: not checked here
            varying.append((blk, A))
    if not varying:
        return
    allA = ca.vertcat(*[ca.vec(A) for _, A in varying])
    syms = ca.symvar(allA)
    row = _values_at_start(comp, [s.name() for s in syms])
    if row is None:
        return
    fA = ca.Function("A", [ca.vertcat(*syms)], [allA])
    with np.errstate(all="ignore"):
        flatA = np.array(fA(row)).ravel()
    k = 0
    for blk, A in varying:
        n = A.numel()
        M = flatA[k:k + n].reshape(A.shape[1], A.shape[0]).T
        k += n
        if np.all(np.isfinite(M)):
            _check_rank(comp, blk, M, True)


def _values_at_start(comp: Compiled, names: list[str]) -> list[float] | None:
    """Values of flat variables at the start: parameters, held values, states, time 0,
    and what the DAE computes from them (None if one depends on an algebraic guess)."""
    flat, dae = comp.flat, comp.dae
    V = flat.vars
    x0 = dict(zip(dae.x, dae.x0))
    solved = [n for n in names if n in V and V[n].kind not in KNOWN_KINDS and n not in x0]
    vals, deps = _start_values(comp, solved)
    z = set(dae.z)
    row = []
    for n in names:
        if n in x0:
            row.append(float(x0[n]))
        elif n in V and V[n].kind in KNOWN_KINDS:
            row.append(float(V[n].value or 0.0))
        elif n in vals and not (deps.get(n, set()) & z):
            row.append(vals[n])
        elif n == flat.time.name():
            row.append(0.0)
        else:
            return None
    return row


def _check_rank(comp: Compiled, blk: Any, M: np.ndarray, varies: bool) -> None:
    sv = np.linalg.svd(M, compute_uv=False)
    top = sv[0] if sv.size else 0.0
    if top > 0 and sv[-1] > RANK_TOL * top:
        return
    rank = int(np.sum(sv > RANK_TOL * top)) if top > 0 else 0
    _raise_singular(comp, blk, rank, varies)


def _raise_singular(comp: Compiled, blk: Any, rank: int, varies: bool) -> None:
    flat = comp.flat
    comps = list(dict.fromkeys(flat.eqs[i].component for i in blk.eqs
                               if flat.eqs[i].component))
    eqs = "; ".join(f"`{flat.eqs[i].origin}`" for i in blk.eqs[:4])
    at = "its parameter and start values" if varies else "any values"
    names = ", ".join(_type(flat, c) for c in comps[:6]) or "connections"
    raise CompileError(
        f"the algebraic loop through {names} is singular at {at}: its "
        f"{len(blk.eqs)} equation(s) {eqs} have rank {rank} of {len(blk.eqs)}, so "
        f"{', '.join(blk.vars[:4])} cannot be solved from them",
        where=comps[0] if comps else None,
        hint="change a gain so that the loop does not cancel itself, or break the loop")


def _check_starts(comp: Compiled) -> list[Note]:
    """Netlist start values (start: of a component) against the initial state."""
    flat, dae = comp.flat, comp.dae
    V = flat.vars
    given = [n for n, v in V.items() if int(v.start_given) == 2 and v.kind == "var"]
    vals, deps = _start_values(comp, given)
    notes: list[Note] = []
    states = set(dae.x)
    z = set(dae.z)
    for n in given:
        if n in states or n in z or n not in vals or deps.get(n, set()) & z:
            continue
        want, got = V[n].start, vals[n]
        if not np.isfinite(got) or abs(got - want) <= 1e-9 * max(1.0, abs(want)) + 1e-12:
            continue
        src = sorted(deps.get(n, set()))
        fixed = [s for s in src if int(V[s].start_given) == 2]
        unit = V[n].unit
        if src and len(fixed) == len(src):
            others = ", ".join(f"{s} = {V[s].start:g} {V[s].unit}" for s in fixed[:3])
            raise CompileError(
                f"the start values conflict: {n} = {want:g} {unit} cannot hold with "
                f"{others}, which it follows from (it is not a state: its initial value is "
                f"{got:g} {unit})", where=V[n].component,
                hint=f"give a start value to {fixed[0]} only, or make them agree")
        from_ = f"it follows from {', '.join(src[:3])}" if src else \
            "it follows from parameters and inputs"
        notes.append(Note(
            f"the start value {n} = {want:g} {unit} is not used: {n} is not a state "
            f"({from_}), and its initial value is {got:g} {unit}"
            + (f"; give the start value to {src[0]} instead" if src else ""),
            V[n].component))
    return notes


def check_compiled(comp: Compiled) -> list[Note]:
    """Raise CompileError for a singular linear block or conflicting start values;
    return warnings for start values that are not used."""
    _singular_blocks(comp)
    return _check_starts(comp)
