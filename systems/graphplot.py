"""A picture of a netlist graph (`cdasys graph`): components as nodes, coloured by domain,
connections as edges; subsystem instances drawn as labelled groups."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import networkx as nx

from cdasys.components.base import REGISTRY

_COLORS = {"rotational": "#4c78a8", "fluid": "#f58518", "signal": "#54a24b",
           "engine": "#e45756", "electrical": "#b279a2", "thermal": "#9d755d",
           "mhsg": "#72b7b2"}


def _group(path: str, depth: int) -> str:
    parts = path.split(".")
    return ".".join(parts[:depth]) if len(parts) > depth else path


def draw_graph(model: Any, out: Path, collapse: int | None = None) -> Path:
    """Draw the model's graph. `collapse` = n draws subsystem instances deeper than n
    levels as one node."""
    from matplotlib.lines import Line2D

    from cdasys.solver.plots import new_figure, save
    g0: nx.MultiGraph = model.graph
    if collapse is None:
        collapse = 1 if g0.number_of_nodes() > 40 else 9
    g = nx.Graph()
    for n, d in g0.nodes(data=True):
        key = _group(n, collapse)
        if key not in g:
            dom = REGISTRY[d["type"]].domain if d["type"] in REGISTRY else ""
            g.add_node(key, label=key if key != n else f"{n}\n{d['type']}", domain=dom,
                       size=0)
        g.nodes[key]["size"] += 1
    for a, b, d in g0.edges(data=True):
        ka, kb = _group(a, collapse), _group(b, collapse)
        if ka != kb:
            sig = d.get("kind") == "signal"
            if g.has_edge(ka, kb):
                g.edges[ka, kb]["signal"] = g.edges[ka, kb]["signal"] and sig
            else:
                g.add_edge(ka, kb, signal=sig)
    n = g.number_of_nodes()
    fig, ax = new_figure((min(22, 6 + 0.35 * n), min(16, 4 + 0.28 * n)))
    try:
        pos = nx.kamada_kawai_layout(g) if n > 1 else {k: (0, 0) for k in g}
    except Exception:
        pos = nx.spring_layout(g, seed=1)
    colors = [_COLORS.get(g.nodes[k]["domain"], "#bab0ac") for k in g]
    sizes = [900 + 250 * min(g.nodes[k]["size"], 12) for k in g]
    phys = [e for e in g.edges if not g.edges[e]["signal"]]
    sigs = [e for e in g.edges if g.edges[e]["signal"]]
    nx.draw_networkx_edges(g, pos, edgelist=phys, ax=ax, alpha=0.7, width=1.4)
    nx.draw_networkx_edges(g, pos, edgelist=sigs, ax=ax, alpha=0.25, style="dashed",
                           width=0.8)
    nx.draw_networkx_nodes(g, pos, ax=ax, node_color=colors, node_size=sizes, alpha=0.9)
    nx.draw_networkx_labels(g, pos, labels={k: g.nodes[k]["label"] for k in g}, ax=ax,
                            font_size=7)
    handles = [Line2D([], [], marker="o", ls="", color=c, label=d)
               for d, c in _COLORS.items() if any(g.nodes[k]["domain"] == d for k in g)]
    handles += [Line2D([], [], color="k", lw=1.4, label="physical connection"),
                Line2D([], [], color="k", lw=0.8, ls="--", alpha=0.4, label="signal")]
    if handles:
        ax.legend(handles=handles, loc="lower left", fontsize=8, title="domain")
    ax.set_title(f"{model.path.name}: {g0.number_of_nodes()} components, "
                 f"{g0.number_of_edges()} connections")
    ax.axis("off")
    save(fig, out)
    return out
