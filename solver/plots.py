"""Plots of results (PNG, matplotlib without a screen): readable axes with units, legends."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components import units as U

from .results import Result


def new_figure(figsize: tuple[float, float] = (8, 4.5), nrows: int = 1, ncols: int = 1,
               **kw: Any) -> tuple[Any, Any]:
    """A matplotlib Figure and its axes, outside pyplot: no backend is selected or
    changed (the user's, in a notebook, stays), no figure is left open."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize, dpi=110)
    return fig, fig.subplots(nrows, ncols, **kw)


def save(fig: Any, path: Path) -> Path:
    """Lay out and write a figure (PNG) through a temporary name renamed at the end."""
    from .store import atomic_path
    fig.set_layout_engine("tight")
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lstrip(".") or "png")
    return Path(path)


def label(name: str) -> str:
    """A readable label of a signal name: cyl1.cyl.p -> cyl1 p (the subsystem's own
    component `cyl`, `unit`, ... is dropped when the name repeats it)."""
    parts = name.split(".")
    if len(parts) >= 3 and parts[1] in ("cyl", "unit", "inner"):
        parts = [parts[0]] + parts[2:]
    return " ".join([".".join(parts[:-1]), parts[-1]]) if len(parts) > 1 else name


def plot_signals(res: Result, spec: dict[str, Any], path: Path) -> Path:
    """One figure: spec = {title, x: time|angle, y: [names], unit: {name: unit} or one unit,
    xlim: [lo, hi] (in s or deg)}."""
    names = spec.get("y") or []
    if isinstance(names, str):
        names = [names]
    xkind = spec.get("x", "time")
    if xkind == "angle" and res.angle is None:
        xkind = "time"
    if xkind == "angle":
        x = (res.angle - res.angle[0]) / (4 * np.pi)  # type: ignore[operator]
        xlabel = "engine cycles since the start"
    else:
        x, xlabel = res.time, "time [s]"
    fig, ax = new_figure()
    units_seen = []
    styles = ["-", "--", "-.", ":"]
    for i, n in enumerate(n for n in names if n in res):
        u = spec.get("unit")
        u = u.get(n) if isinstance(u, dict) else u
        unit = u or res.unit(n)
        y = res.get(n, unit) if u else res[n]
        # drawn in order with line styles and a falling width: a trace equal to
        # another stays visible over it
        ax.plot(x, y, label=f"{label(n)} [{U.pretty(unit)}]", ls=styles[i % 4],
                lw=max(0.7, 1.6 - 0.25 * i))
        units_seen.append(U.pretty(unit))
    ax.set_xlabel(xlabel)
    quantity = spec.get("ylabel") or (spec.get("title") or "value").split(",")[0]
    unit = units_seen[0] if len(set(units_seen)) == 1 and units_seen else ""
    ax.set_ylabel(quantity if "[" in quantity or not unit else f"{quantity} [{unit}]")
    if spec.get("xlim"):
        ax.set_xlim(*spec["xlim"])
    ax.set_title(spec.get("title") or ", ".join(label(n) for n in names))
    ax.grid(True, alpha=0.3)
    if names:
        ax.legend(fontsize=8, loc="best")
    return save(fig, path)


def default_plots(res: Result, max_signals: int = 8) -> list[dict[str, Any]]:
    """Signals grouped by unit, a figure per unit, when a netlist asks for no plots."""
    groups: dict[str, list[str]] = {}
    for n in res.names():
        if n.startswith("der("):
            continue
        groups.setdefault(res.unit(n), []).append(n)
    specs = []
    for u, ns in list(groups.items())[:4]:
        specs.append({"title": f"signals in {U.pretty(u)}", "y": ns[:max_signals],
                      "file": f"signals_{len(specs) + 1}.png"})
    return specs
