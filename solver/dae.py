"""Compile steps 7-8: solve the sorted blocks and build the CasADi DAE.

Each block from `sort_blt` is solved in order. A scalar equation linear in its unknown,
or a block of equations linear in its unknowns, is solved symbolically. A nonlinear
block is torn: a few tearing variables are kept as algebraic unknowns `z` of the DAE
(their equations become its residuals), the rest of the block is solved explicitly from
them. What sorts to an ODE (no `z`) is integrated by CVODES, the rest by IDAS.

The result, `DAE`, holds states `x`, algebraics `z`, tunable parameters `p` and the held
inputs `d` written by sampled blocks, with every name in `component.variable` form and
expressions for every variable of the model (`outputs`).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import casadi as ca
import networkx as nx
import numpy as np

from .flat import FlatSystem
from .flatten import CompileError
from .structure import Block, states_of


@dataclass
class DAE:
    t: ca.SX
    x: list[str]
    z: list[str]
    p: list[str]
    d: list[str]
    xs: ca.SX
    zs: ca.SX
    ps: ca.SX
    ds: ca.SX
    ode: ca.SX
    alg: ca.SX
    names: list[str]
    exprs: ca.SX
    units: dict[str, str]
    x0: np.ndarray
    z0: np.ndarray
    p0: np.ndarray
    d0: np.ndarray
    x_nom: np.ndarray
    z_nom: np.ndarray
    descriptions: dict[str, str] = field(default_factory=dict)
    torn: list[list[str]] = field(default_factory=list)
    #: states kept in the Newton system although nothing depends on them (exact accounts)
    exact: set[str] = field(default_factory=set)

    @property
    def is_ode(self) -> bool:
        return len(self.z) == 0

    def summary(self) -> dict[str, int]:
        return {"states": len(self.x), "algebraics": len(self.z), "parameters": len(self.p),
                "held_inputs": len(self.d)}

    def index_of(self, name: str, where: str = "x") -> int:
        return getattr(self, where).index(name)


def _solve_linear(res: ca.SX, syms: ca.SX) -> ca.SX | None:
    A = ca.jacobian(res, syms)
    if ca.depends_on(A, syms):
        return None
    b = ca.substitute(res, syms, ca.DM.zeros(syms.numel()))
    if syms.numel() == 1:
        return -b / A
    return ca.solve(A, -b)


def _tear(flat: FlatSystem, blk: Block) -> tuple[list[str], list[int], list[tuple[list[int],
                                                                               list[str]]]]:
    """Greedy tearing of a nonlinear block: returns (tearing vars, residual eqs, ordered
    sub-blocks solved explicitly given the tearing vars)."""
    V = flat.vars
    eqs, vs = list(blk.eqs), list(blk.vars)
    match = dict(zip(eqs, vs))  # equation -> variable (from the global matching)
    inc = {i: {s.name() for s in ca.symvar(flat.eqs[i].res)} & set(vs) for i in eqs}
    tear: list[str] = []
    while True:
        rest = [i for i in eqs if match[i] not in tear]
        solved = {match[i]: i for i in rest}
        g = nx.DiGraph()
        g.add_nodes_from(rest)
        for i in rest:
            for v in inc[i]:
                if v in solved and solved[v] != i:
                    g.add_edge(solved[v], i)
        cond = nx.condensation(g)
        order = list(nx.topological_sort(cond))
        bad = None
        seq = []
        for c in order:
            mem = sorted(cond.nodes[c]["members"])
            if len(mem) > 1:
                bad = mem
                break
            i = mem[0]
            s = V[match[i]].sym
            if ca.depends_on(ca.jacobian(flat.eqs[i].res, s), s):
                tear.append(match[i])   # nonlinear in its own variable: tear that one
                bad = []
                break
            seq.append(([i], [match[i]]))
        if bad is None:
            resid = [i for i in eqs if match[i] in tear]
            return tear, resid, seq
        if not bad:
            continue
        # tear the variable of the loop that appears in most of its equations, preferring
        # one that appears nonlinearly (it could not be solved for explicitly anyway)
        counts: dict[str, tuple[int, int]] = {}
        for i in bad:
            for v in inc[i]:
                if v not in tear and any(match[j] == v for j in bad):
                    s = V[v].sym
                    nl = int(ca.depends_on(ca.jacobian(flat.eqs[i].res, s), s))
                    c, n = counts.get(v, (0, 0))
                    counts[v] = (c + 1, n + nl)
        if not counts:
            counts = {match[i]: (1, 0) for i in bad}
        tear.append(max(sorted(counts), key=lambda v: counts[v]))


def solve_blocks(flat: FlatSystem, blocks: list[Block]) -> DAE:
    """Step 7: explicit solutions of the sorted blocks, tearing of nonlinear ones."""
    V = flat.vars
    states = states_of(flat)
    solved_syms: list[ca.SX] = []
    solved_defs: list[ca.SX] = []
    z: list[str] = []
    alg: list[ca.SX] = []
    torn: list[list[str]] = []

    def push(names: list[str], sol: ca.SX) -> None:
        for k, n in enumerate(names):
            solved_syms.append(V[n].sym)
            solved_defs.append(sol[k])

    for blk in blocks:
        res = ca.vertcat(*[flat.eqs[i].res for i in blk.eqs])
        syms = ca.vertcat(*[V[n].sym for n in blk.vars])
        sol = _solve_linear(res, syms) if len(blk.vars) <= 16 else None
        if sol is not None:
            push(blk.vars, sol)
            continue
        tear, resid, seq = _tear(flat, blk)
        torn.append(tear)
        z += tear
        for eqs_, vs in seq:
            r = ca.vertcat(*[flat.eqs[i].res for i in eqs_])
            s = ca.vertcat(*[V[n].sym for n in vs])
            sl = _solve_linear(r, s)
            assert sl is not None
            push(vs, sl)
        alg += [flat.eqs[i].res for i in resid]

    names = [n for n in V if V[n].kind not in ("param",)]
    exprs = []
    for n in names:
        if n in flat.aliases:
            s, r = flat.aliases[n]
            exprs.append(s * V[r].sym)
        else:
            exprs.append(V[n].sym)
    ode_list = [V[flat.der_of[x]].sym for x in states]
    ex = [ca.vertcat(*ode_list) if ode_list else ca.SX(0, 1),
          ca.vertcat(*alg) if alg else ca.SX(0, 1),
          ca.vertcat(*exprs)]
    if solved_syms:
        ex = _resolve(solved_syms, solved_defs, ex)
    ode, alg_e, out = ex
    p_names = [n for n, v in V.items() if v.kind == "param"]
    d_names = [n for n, v in V.items() if v.kind in ("discrete", "table", "held")]
    xs = ca.vertcat(*[V[n].sym for n in states]) if states else ca.SX(0, 1)
    zs = ca.vertcat(*[V[n].sym for n in z]) if z else ca.SX(0, 1)
    ps = ca.vertcat(*[V[n].sym for n in p_names]) if p_names else ca.SX(0, 1)
    ds = ca.vertcat(*[V[n].sym for n in d_names]) if d_names else ca.SX(0, 1)
    free = set(s.name() for s in ca.symvar(ca.vertcat(ode, alg_e, out)))
    known = {flat.time.name()} | set(states) | set(z) | set(p_names) | set(d_names)
    left = sorted(free - known)
    if left:
        raise CompileError("internal: unresolved symbols after solving: " + ", ".join(left[:5]))
    units = {n: V[n].unit for n in V}
    dae = DAE(
        t=flat.time, x=states, z=z, p=p_names, d=d_names, xs=xs, zs=zs, ps=ps, ds=ds,
        ode=ode, alg=alg_e, names=names, exprs=out, units=units,
        x0=np.array([V[n].start for n in states], dtype=float),
        z0=np.array([V[n].start for n in z], dtype=float),
        p0=np.array([V[n].value for n in p_names], dtype=float),
        d0=np.array([V[n].value or 0.0 for n in d_names], dtype=float),
        x_nom=np.array([_nom(V[n]) for n in states], dtype=float),
        z_nom=np.array([_nom(V[n]) for n in z], dtype=float),
        descriptions={n: V[n].description for n in V},
        torn=torn,
        exact={n for n in states if V[n].exact},
    )
    flat.steps.append("solve_blocks")
    return dae


def _resolve(syms: list[ca.SX], defs: list[ca.SX], ex: list[ca.SX]) -> list[ca.SX]:
    """Substitute the solved variables (definitions in topological order) out of `ex`.

    Each definition is resolved once, replacing only the solved symbols it refers to
    directly by their already resolved expressions, so the expression graph is shared and
    the work is linear in its size. (casadi 3.8.2's substitute_inplace drops the
    arguments of call nodes such as parametric interpolants: not used here.)"""
    resolved: dict[str, ca.SX] = {}
    for s, d in zip(syms, defs):
        deps = [v for v in ca.symvar(d) if v.name() in resolved]
        if deps:
            d = ca.substitute([d], deps, [resolved[v.name()] for v in deps])[0]
        resolved[s.name()] = d
    out = []
    for e in ex:
        deps = [v for v in ca.symvar(e) if v.name() in resolved]
        out.append(ca.substitute([e], deps, [resolved[v.name()] for v in deps])[0]
                   if deps else e)
    return out


def _nom(v) -> float:  # type: ignore[no-untyped-def]
    n = abs(v.nominal) if v.nominal else 0.0
    if n == 0.0:
        n = abs(v.start) if v.start else 1.0
    return float(n)


# ----------------------------------------------------------------------- functions


@dataclass
class SegmentFunctions:
    """The scaled segment DAE of a model: the whole right-hand side, and its two parts
    (what the Newton iteration needs, and the accounting integrals)."""

    f: ca.Function          # (t=s, x, z, p=[p; d; extra], u) -> (ode, alg, quad, zero)
    dyn: ca.Function        # the same inputs -> (ode, alg)
    quad: ca.Function       # the same inputs -> (quad)
    key: str                # cache key of the compiled library
    subs_in: list[ca.SX] = field(default_factory=list)


def segment_functions(dae: DAE, domain: str = "time",
                      crank: str | None = None) -> SegmentFunctions:
    """Build the integrator's DAE function for one segment, in scaled variables.

    Time domain: s in [0, 1], t = t0 + s*T, dx/ds = T f.  Crank domain: the independent
    variable is the crank angle; time is an extra state, dx/ds = D f/omega, dt/ds = D/omega,
    where omega is the derivative of the crank angle state and D the segment's angle span.
    States and algebraics are scaled by their nominal values."""
    s = ca.SX.sym("s")
    nx = len(dae.x)
    dyn, quad = split_quadratures(dae, crank)
    xd = ca.SX.sym("xn", len(dyn))
    # the full scaled state: the quadratures appear in no expression of the dynamics
    xn = ca.SX.zeros(nx)
    for i, k in enumerate(dyn):
        xn[k] = xd[i]
    zn = ca.SX.sym("zn", len(dae.z))
    p = ca.SX.sym("p", dae.ps.numel())
    d = ca.SX.sym("d", dae.ds.numel())
    # nominal values are inputs, not constants: a model whose start values change keeps
    # its hash (and its compiled library)
    xnom = ca.SX.sym("x_nom", len(dae.x))
    znom = ca.SX.sym("z_nom", len(dae.z))
    x = xn * xnom
    zz = zn * znom
    subs_in = [dae.xs, dae.zs, dae.ps, dae.ds, dae.t]
    if domain == "time":
        t0, T = ca.SX.sym("t0"), ca.SX.sym("T")
        t = t0 + s * T
        ode, alg = ca.substitute([dae.ode, dae.alg], subs_in, [x, zz, p, d, t])
        f_all = T * ode / xnom
        extra = ca.vertcat(t0, T)
        xin = xd
    else:
        if crank not in dae.x:
            raise CompileError(f"the crank angle variable '{crank}' is not a state of the "
                               "model", hint="name an Inertia's phi, e.g. crank.phi")
        k = dae.x.index(crank)
        tn = ca.SX.sym("t_state")
        D, T = ca.SX.sym("D"), ca.SX.sym("Tunused")
        ode, alg = ca.substitute([dae.ode, dae.alg], subs_in, [x, zz, p, d, tn])
        omega = ode[k]
        f_all = D * ode / omega / xnom
        extra = ca.vertcat(D, T)
        xin = ca.vertcat(xd, tn)
    f_ode = f_all[dyn] if dyn else ca.SX(0, 1)
    f_quad = f_all[quad] if quad else ca.SX(0, 1)
    if domain != "time":
        f_ode = ca.vertcat(f_ode, D / omega)
    if xin.numel() == 0:
        # a purely algebraic model: integrate a dummy state that stays zero
        xin = ca.SX.sym("no_state")
        f_ode = ca.SX(0)
    pin = ca.vertcat(p, d, extra, xnom, znom)
    ins = [s, xin, zn, pin, ca.SX(0, 1)]
    # common subexpression elimination: the media polynomials, geometry and flow laws
    # appear many times in a model; merging them makes the function ~3x smaller
    opts = {"cse": True}
    f = ca.Function("cdasys_dae", ins, [f_ode, alg, f_quad, ca.SX(0, 1)], ca.dyn_in(),
                    ca.dyn_out(), opts)
    # the parts under the names the SUNDIALS integrators ask their oracle for (daeF,
    # quadF; jacF in solver/ccode.py): compiled, CasADi loads them from the library as
    # they are, with no MX wrapper around them (solver/ccode.py)
    f_dyn = ca.Function("daeF", ins, [f_ode, alg], ["t", "x", "z", "p", "u"],
                        ["ode", "alg"], opts)
    f_q = ca.Function("quadF", ins, [f_quad], ["t", "x", "z", "p", "u"], ["quad"], opts)
    # the key of the DAE function alone: the output selection has its own library
    # (compile_functions), so choosing other outputs never recompiles the DAE
    return SegmentFunctions(f, f_dyn, f_q, function_key(f, domain + "-split-jacF"),
                            subs_in)


def output_function(dae: DAE, names: list[str], name: str = "cdasys_out") -> ca.Function:
    """(x, z, [p; x_nom; z_nom], d, t) -> the signals `names`, at one point (scaled
    states and algebraics, as the integrator holds them)."""
    xn = ca.SX.sym("xn", len(dae.x))
    zn = ca.SX.sym("zn", len(dae.z))
    p = ca.SX.sym("p", dae.ps.numel())
    d = ca.SX.sym("d", dae.ds.numel())
    xnom = ca.SX.sym("x_nom", len(dae.x))
    znom = ca.SX.sym("z_nom", len(dae.z))
    tt = ca.SX.sym("t")
    pos = {n: i for i, n in enumerate(dae.names)}
    idx = [pos[n] for n in names]
    outs = dae.exprs[idx] if idx else ca.SX(0, 1)
    outs = ca.substitute([outs], [dae.xs, dae.zs, dae.ps, dae.ds, dae.t],
                         [xn * xnom, zn * znom, p, d, tt])[0]
    return ca.Function(name, [xn, zn, ca.vertcat(p, xnom, znom), d, tt], [outs],
                       {"cse": True})


def function_key(f: ca.Function, salt: str = "") -> str:
    """The cache key of a function: a hash of its serialized form and CasADi's version."""
    return hashlib.sha256((f.serialize() + ca.__version__ + salt).encode()).hexdigest()[:24]


def split_quadratures(dae: DAE, crank: str | None = None) -> tuple[list[int], list[int]]:
    """Indices of the states that the dynamics depend on, and of the others: pure
    integrals (work, heat, mass accounts) that CasADi integrates as quadratures, outside
    the Newton iterations and the Jacobian (a smaller linear system at every step)."""
    nx = len(dae.x)
    if nx == 0:
        return [], []
    sp = ca.jacobian_sparsity(ca.vertcat(dae.ode, dae.alg), dae.xs)
    used = set(sp.get_col())
    keep = dae.x.index(crank) if crank in dae.x else None
    dyn = [k for k in range(nx) if k in used or k == keep or dae.x[k] in dae.exact]
    quad = [k for k in range(nx) if k not in dyn]
    return dyn, quad
