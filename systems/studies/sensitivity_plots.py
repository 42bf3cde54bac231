"""The tornado plots of the sensitivity study (sensitivity.py):

- tornado_torque_deviation.png: per controller (paper, limit-aware) and the zero-lag
  bound, the TD reduction at the low and high end of each assumption, as bars from the
  baseline, the assumptions sorted by their swing (largest on top);
- tornado_power.png: the same for the MHSG average power.

Drawn outside pyplot (`cdasys.solver.plots.new_figure`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cdasys.solver.plots import new_figure, save

PANELS = [("paper", "paper's controller"), ("limit_aware", "limit-aware controller"),
          ("bound", "zero-lag bound")]
LOW, HIGH = "#4c72b0", "#dd8452"


def _tornado(s: dict[str, Any], index: str, label: str, scale: float, out: Path,
             name: str, panels: list[tuple[str, str]], fmt: str = "{:.1f}") -> str | None:
    base = s["baseline"]
    panels = [(m, t) for m, t in panels if f"{m}.{index}" in base]
    if not panels:
        return None
    names = list(reversed(s["ranking"]))           # the largest swing on top
    fig, axs = new_figure((4.6 * len(panels), 0.9 + 0.42 * len(names)), 1, len(panels),
                          squeeze=False, sharey=True)
    for ax, (m, title) in zip(axs[0], panels):
        f = f"{m}.{index}"
        b = base[f] * scale
        for y, n in enumerate(names):
            a = s["assumptions"][n]
            # the two ends side by side (low above, high below): both stay visible
            # when they fall on the same side of the baseline
            for end, col, dy in (("at_low", LOW, 0.19), ("at_high", HIGH, -0.19)):
                v = a[end].get(f)
                if v is None:
                    continue
                v *= scale
                ax.barh(y + dy, v - b, left=b, color=col, height=0.38,
                        label={"at_low": "low end", "at_high": "high end"}[end]
                        if y == 0 else None)
                ax.annotate(fmt.format(v), (v, y + dy), xytext=(3 if v >= b else -3, 0),
                            textcoords="offset points", ha="left" if v >= b else "right",
                            va="center", fontsize=6.5)
        ax.axvline(b, color="k", lw=0.8)
        ax.set_yticks(range(len(names)))
        ax.set_yticklabels([n.replace("_", " ") for n in names], fontsize=8)
        ax.set_title(f"{title} (baseline {fmt.format(b)})", fontsize=9)
        ax.set_xlabel(label, fontsize=8)
        ax.grid(axis="x", alpha=0.3)
        lo, hi = ax.get_xlim()
        pad = 0.12 * (hi - lo)
        ax.set_xlim(lo - pad, hi + pad)
    axs[0][0].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Sensitivity of the MHSG result: {label} at each end of each "
                 "assumption's range (one at a time)", fontsize=9)
    save(fig, out / name, layout="tight")
    return name


def tornado_plots(s: dict[str, Any], out: Path) -> list[str]:
    files = [_tornado(s, "torque_deviation_reduction", "TD reduction [%]", 100.0, out,
                      "tornado_torque_deviation.png", PANELS),
             _tornado(s, "mhsg_average_power", "MHSG average power [kW]", 1.0, out,
                      "tornado_power.png", PANELS[:2], "{:.2f}")]
    return [f for f in files if f]
