"""Compile steps 0-4: check units, instantiate, connect, eliminate aliases, check balance.

Steps 0-2 are in their own modules (unitcheck.py, instantiate.py, connect.py); steps 3-4
here; this module is where a user imports them all from.

Each step is a plain function of a FlatSystem (or of the components), so that a user can
run the pipeline one step at a time and look at what each produced:

    flat = instantiate(components)          # symbols and component equations
    connect(flat, connections)              # connection sets -> equations
    eliminate_aliases(flat)                 # a = b and a = -b removed
    check_balance(flat)                     # equations vs unknowns, per component
"""

from __future__ import annotations

import casadi as ca

from .connect import connect
from .errors import BalanceError, CompileError
from .flat import Connection, ConnectionSet, Eq, FlatSystem, PortInfo, Var, split_port
from .instantiate import instantiate
from .unitcheck import check_units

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


__all__ = ["BalanceError", "CompileError", "Connection", "ConnectionSet", "PortInfo",
           "split_port", "check_units", "instantiate", "connect", "eliminate_aliases",
           "check_balance"]
