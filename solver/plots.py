"""Plots of results (PNG, matplotlib without a screen): readable axes with units, legends."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components import units as U

from .results import Result


def _mpl():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_signals(res: Result, spec: dict[str, Any], path: Path) -> Path:
    """One figure: spec = {title, x: time|angle, y: [names], unit: {name: unit} or one unit,
    xlim: [lo, hi] (in s or deg)}."""
    plt = _mpl()
    names = spec.get("y") or []
    if isinstance(names, str):
        names = [names]
    xkind = spec.get("x", "time")
    if xkind == "angle" and res.angle is None:
        xkind = "time"
    x = np.degrees(res.angle) if xkind == "angle" else res.time
    xlabel = "crank angle [deg]" if xkind == "angle" else "time [s]"
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=110)
    units_seen = []
    for n in names:
        if n not in res:
            continue
        u = spec.get("unit")
        u = u.get(n) if isinstance(u, dict) else u
        unit = u or res.unit(n)
        y = res.get(n, unit) if u else res[n]
        ax.plot(x, y, label=f"{n} [{U.pretty(unit)}]", lw=1.2)
        units_seen.append(U.pretty(unit))
    ax.set_xlabel(xlabel)
    ylabel = spec.get("ylabel") or (units_seen[0] if len(set(units_seen)) == 1 and units_seen
                                    else "value")
    ax.set_ylabel(ylabel if "[" in ylabel else f"[{ylabel}]")
    if spec.get("xlim"):
        ax.set_xlim(*spec["xlim"])
    ax.set_title(spec.get("title") or ", ".join(names))
    ax.grid(True, alpha=0.3)
    if names:
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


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
