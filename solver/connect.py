"""Compile step 2: connect, the connection sets of the netlist as equations (acausal
connectors: potentials equal, flows sum to zero, stream variables mixed; signals and
tables: one writer, any readers)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import casadi as ca
import networkx as nx

from cdasys.components import units as U
from cdasys.components.fluid.streams import M_FLOW_SMALL, inflow

from .errors import CompileError
from .flat import Connection, ConnectionSet, Eq, FlatSystem, PortInfo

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
