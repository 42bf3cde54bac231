"""Compile steps 5-6: index reduction, matching and block-lower-triangular sorting.

The structural view of the system: which unknowns each equation contains. States are
known when sorting (their derivatives are the unknowns), so a system of index 0 or 1
matches every equation to one unknown. When a constraint involves states only (two
inertias joined rigidly, a gear between inertias, a prescribed speed on an inertia) the
matching fails: `reduce_index` then differentiates the constraints (Pantelides 1988) and
chooses dummy derivatives (Mattsson and Soderlind 1993) so that the remaining states are
independent. `sort_blt` orders the equations into blocks (the strongly connected
components of the dependency graph, networkx) that are solved one after the other.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import casadi as ca
import networkx as nx
import numpy as np

from .flat import KNOWN_KINDS, Eq, FlatSystem, Var
from .flatten import BalanceError


@dataclass
class Block:
    eqs: list[int]
    vars: list[str]


def states_of(flat: FlatSystem) -> list[str]:
    dummy = getattr(flat, "dummy", set())
    return [v for v, d in flat.der_of.items() if d not in dummy]


def sort_unknowns(flat: FlatSystem) -> list[str]:
    st = set(states_of(flat))
    return [v.name for v in flat.unknowns() if v.name not in st]


def incidence(flat: FlatSystem, unknowns: set[str]) -> list[list[str]]:
    inc = []
    for e in flat.eqs:
        inc.append([s.name() for s in ca.symvar(e.res) if s.name() in unknowns])
    return inc


def _match(inc: list[list[str]], unknowns: list[str]) -> dict[int, str]:
    """A maximum matching of equations to unknowns (Hopcroft-Karp). The graph's nodes
    are integers (equation i: i, the k-th unknown: n + k): networkx iterates sets of
    nodes, and integers hash the same in every process, strings do not (hash
    randomization), so the matching, the model and its compiled library's key are the
    same from run to run."""
    n = len(inc)
    col = {v: n + k for k, v in enumerate(unknowns)}
    g = nx.Graph()
    g.add_nodes_from(range(n))
    g.add_nodes_from(col.values())
    for i, vs in enumerate(inc):
        for v in vs:
            g.add_edge(i, col[v])
    m = nx.bipartite.hopcroft_karp_matching(g, top_nodes=range(n))
    return {i: unknowns[m[i] - n] for i in range(n) if i in m}


# ----------------------------------------------------------------------- 5. index


def reduce_index(flat: FlatSystem, max_order: int = 4) -> FlatSystem:
    """Step 5: make the system index 1. Nothing happens if it already is; otherwise the
    constraints between states are differentiated and dummy derivatives are chosen.
    Raises BalanceError naming the constraint when it cannot be reduced."""
    flat.dummy = getattr(flat, "dummy", set())  # type: ignore[attr-defined]
    unk = sort_unknowns(flat)
    inc = incidence(flat, set(unk))
    m = _match(inc, unk)
    if len(m) == len(flat.eqs) == len(unk):
        flat.steps.append("reduce_index (index <= 1)")
        return flat
    if len(flat.eqs) != len(unk):
        raise BalanceError(f"the system has {len(flat.eqs)} equations for {len(unk)} unknowns")
    _pantelides(flat, max_order)
    _dummy_derivatives(flat)
    flat.steps.append("reduce_index (Pantelides + dummy derivatives)")
    return flat


def _ensure_der(flat: FlatSystem, v: Var) -> Var:
    dn = flat.der_of.get(v.name)
    if dn is not None:
        return flat.vars[dn]
    dn = f"der({v.name})"
    unit = f"({v.unit})/s" if v.unit not in ("1", "") else "1/s"
    d = Var(dn, ca.SX.sym(dn), unit, "der", v.component, base=v.name, nominal=v.nominal,
            description=f"derivative of {v.name}")
    flat.add_var(d)
    flat.der_of[v.name] = dn
    return d


def _differentiate(flat: FlatSystem, i: int) -> int:
    e = flat.eqs[i]
    by_sym = flat.by_sym()
    vs, dvs = [], []
    for s in ca.symvar(e.res):
        v = by_sym.get(s.name())
        if v is None or v.kind in KNOWN_KINDS:
            continue
        if v.name in flat.aliases:
            continue
        vs.append(s)
        dvs.append(_ensure_der(flat, v).sym)
    dres = ca.jtimes(e.res, ca.vertcat(*vs), ca.vertcat(*dvs)) if vs else ca.SX(0)
    if ca.depends_on(e.res, flat.time):
        dres = dres + ca.jacobian(e.res, flat.time)
    origin = e.origin if e.origin.startswith("d/dt") else e.origin
    flat.eqs.append(Eq(dres, f"d/dt [{origin}]", e.component, "derivative", parent=i))
    return len(flat.eqs) - 1


def _pantelides(flat: FlatSystem, max_order: int) -> None:
    sys.setrecursionlimit(max(10000, sys.getrecursionlimit()))
    n0 = len(flat.eqs)
    eq_der: dict[int, int] = {}
    order = {i: 0 for i in range(n0)}
    assign: dict[str, int] = {}

    def candidates(i: int) -> list[str]:
        names = []
        for s in ca.symvar(flat.eqs[i].res):
            n = s.name()
            v = flat.vars.get(n)
            if v is None or v.kind in KNOWN_KINDS or n in flat.aliases:
                continue
            names.append(n)
        return names

    cache: dict[int, list[str]] = {}

    def inc(i: int) -> list[str]:
        if i not in cache:
            cache[i] = candidates(i)
        return cache[i]

    def augment(j: int, ce: set[int], cv: set[str]) -> bool:
        """Pantelides' augmenting path search from equation j (colouring as it goes)."""
        ce.add(j)
        hi = [v for v in inc(j) if v not in flat.der_of]
        for v in hi:
            if v not in assign:
                assign[v] = j
                return True
        for v in hi:
            if v not in cv:
                cv.add(v)
                if augment(assign[v], ce, cv):
                    assign[v] = j
                    return True
        return False

    for k in range(n0):
        i = k
        while True:
            ce: set[int] = set()
            cv: set[str] = set()
            if augment(i, ce, cv):
                break
            if any(order[j] >= max_order for j in ce):
                roots = []
                for j in sorted(ce):
                    r = j
                    while flat.eqs[r].parent is not None:
                        r = flat.eqs[r].parent
                    if r not in roots:
                        roots.append(r)
                raise BalanceError(
                    "the equations cannot be solved: these determine the same variables "
                    "(over-determined or singular): " + "; ".join(
                        f"`{flat.eqs[r].origin}`" for r in roots[:4]),
                    where=flat.eqs[roots[0]].component)
            for v in cv:
                _ensure_der(flat, flat.vars[v])
            for j in sorted(ce):
                if j not in eq_der:
                    d = _differentiate(flat, j)
                    eq_der[j] = d
                    order[d] = order[j] + 1
            for v in cv:
                assign[flat.der_of[v]] = eq_der[assign[v]]
            i = eq_der[i]
    flat.eq_der = eq_der  # type: ignore[attr-defined]
    flat.eq_order = order  # type: ignore[attr-defined]


def _numeric_jacobian(flat: FlatSystem, eqs: list[int], cols: list[str]) -> np.ndarray:
    res = ca.vertcat(*[flat.eqs[i].res for i in eqs])
    J = ca.jacobian(res, ca.vertcat(*[flat.vars[c].sym for c in cols]))
    syms = ca.symvar(J)
    f = ca.Function("J", [ca.vertcat(*syms)] if syms else [ca.SX.sym("_", 0)], [J])
    rng = np.random.default_rng(1)
    vals = []
    for s in syms:
        v = flat.vars.get(s.name())
        base = (v.value if v is not None and v.kind == "param" and v.value is not None else
                (v.start if v is not None else 0.0)) or 1.0
        vals.append(base * (1.0 + 0.01 * rng.standard_normal()))
    return np.array(f(vals)).reshape(len(eqs), len(cols))


def _dummy_derivatives(flat: FlatSystem) -> None:
    eq_der: dict[int, int] = flat.eq_der  # type: ignore[attr-defined]
    parent = {d: e for e, d in eq_der.items()}
    base_of = {d: b for b, d in flat.der_of.items()}
    comp_order = {c: i for i, c in enumerate(flat.components)}
    highest = [i for i in range(len(flat.eqs)) if i not in eq_der and i in parent]
    g = highest
    # variables of g at their highest derivative
    z = sorted({n for i in g for n in (s.name() for s in ca.symvar(flat.eqs[i].res))
                if n in flat.vars and flat.vars[n].kind == "der" and n not in flat.der_of})
    while g:
        # prefer, as dummies, derivatives of derivatives (keep the component's own
        # variables, w rather than der(phi), as states), then derivatives of later
        # components (keep upstream states)
        z = sorted(z, key=lambda n: (0 if base_of.get(n) in base_of else 1,
                                     -comp_order.get(flat.vars[n].component, 0), n))
        J = _numeric_jacobian(flat, g, z)
        chosen: list[int] = []
        rank = 0
        for c in range(len(z)):
            trial = chosen + [c]
            r = np.linalg.matrix_rank(J[:, trial], tol=1e-9 * max(1.0, np.abs(J).max()))
            if r > rank:
                chosen, rank = trial, r
            if rank == len(g):
                break
        if rank < len(g):
            raise BalanceError("cannot choose independent states: the constraints "
                               + "; ".join(f"`{flat.eqs[i].origin}`" for i in g)
                               + " are singular", where=flat.eqs[g[0]].component)
        picked = [z[c] for c in chosen]
        flat.dummy.update(picked)  # type: ignore[attr-defined]
        g = [parent[i] for i in g if parent[i] in parent]
        # the next level: the picked derivatives differentiated once less, where those
        # are themselves derivatives
        z = list(dict.fromkeys(base_of[n] for n in picked
                               if n in base_of and base_of[n] in base_of))
        if g and not z:
            raise BalanceError("index reduction found no derivative to make a dummy for "
                               + "; ".join(f"`{flat.eqs[i].origin}`" for i in g),
                               where=flat.eqs[g[0]].component)


# ----------------------------------------------------------------------- 6. sort


def sort_blt(flat: FlatSystem) -> list[Block]:
    """Step 6: match each equation to the unknown it is solved for (Hopcroft-Karp) and
    order the equations in blocks (Tarjan's strongly connected components, networkx):
    each block depends only on states, inputs, parameters and earlier blocks."""
    unk = sort_unknowns(flat)
    uset = set(unk)
    inc = incidence(flat, uset)
    m = _match(inc, unk)
    if len(m) < len(flat.eqs) or len(unk) != len(flat.eqs):
        raise _singular(flat, inc, unk, m)
    solved_by = {v: i for i, v in m.items()}
    g = nx.DiGraph()
    g.add_nodes_from(range(len(flat.eqs)))
    for i, vs in enumerate(inc):
        for v in vs:
            j = solved_by[v]
            if j != i:
                g.add_edge(j, i)
    cond = nx.condensation(g)
    blocks = []
    for c in nx.topological_sort(cond):
        members = sorted(cond.nodes[c]["members"])
        blocks.append(Block(members, [m[i] for i in members]))
    flat.steps.append("sort_blt")
    return blocks


def _singular(flat: FlatSystem, inc: list[list[str]], unk: list[str],
              m: dict[int, str]) -> BalanceError:
    matched_v = set(m.values())
    free_v = [v for v in unk if v not in matched_v]
    free_e = [i for i in range(len(flat.eqs)) if i not in m]
    parts = []
    if free_e:
        parts.append("over-determined: " + "; ".join(
            f"`{flat.eqs[i].origin}`" for i in free_e[:4]) +
            " (no unknown left for this equation)")
    if free_v:
        parts.append("not determined by any equation: " + ", ".join(free_v[:6]))
    where = flat.eqs[free_e[0]].component if free_e else (
        flat.vars[free_v[0]].component if free_v else None)
    return BalanceError("the equations cannot be solved: " + " and ".join(parts), where=where)
