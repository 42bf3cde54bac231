"""The table and maps of a sweep (sweep.py): sweep.csv assembled from the point
files in grid order, and the paper's Fig. 18 as maps over the first two grid axes."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:       # sweep.py imports this module at its end
    from .sweep import Sweep


def write_table(sweep: Sweep, out: Path) -> Path:
    """sweep.csv: a row per grid point (in grid order), the point's coordinates, each
    controller's indices, the engine's BMEP and BSFC, status and error."""
    from .sweep import _read_point
    pts = sweep.points()
    recs = [_read_point(out, pt) for pt in pts]
    cols: list[str] = []
    units: dict[str, str] = {}
    for r in recs:
        units.update(r.get("units") or {})
        for k in (r.get("row") or {}):
            if k not in cols:
                cols.append(k)
    head = [f"{n} [{u}]" for n, u, _ in sweep.axes] + \
        [f"{c} [{units.get(c, '1')}]" for c in cols] + ["status", "error"]
    path = out / "sweep.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for pt, r in zip(pts, recs):
            row = r.get("row") or {}
            status = "ok" if r.get("ok") else ("failed" if r else "missing")
            w.writerow([repr(pt[n][0]) for n, _, _ in sweep.axes] +
                       [_fmt(row.get(c)) for c in cols] + [status, r.get("error", "")])
    return path


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    return str(v)


def read_table(path: Path) -> list[dict[str, str]]:
    with open(path) as fh:
        return list(csv.DictReader(fh))


MAPS = [("torque_deviation_reduction", "torque deviation reduction [%]", 100.0),
        ("peak_to_peak_reduction", "peak-to-peak reduction [%]", 100.0),
        ("mhsg_average_power", "MHSG average power [kW]", 1.0),
        ("fuel_benefit", "fuel benefit against normal mode [%]", 100.0)]


def write_maps(sweep: Sweep, out: Path) -> list[str]:
    """The paper's Fig. 18: maps over the first two grid axes of the torque deviation
    reduction, the peak-to-peak reduction and the MHSG average power, one panel per
    controller (a line plot for a one-axis sweep)."""
    import numpy as np

    from cdasys.solver.plots import new_figure, save

    from .sweep import _read_point
    pts = sweep.points()
    recs = [_read_point(out, pt) for pt in pts]
    if not any("paper.torque_deviation_reduction" in (r.get("row") or {}) or
               "limit_aware.torque_deviation_reduction" in (r.get("row") or {})
               for r in recs):
        return []
    files = []
    ax_names = [a[0] for a in sweep.axes]
    for key, label, scale in MAPS:
        # a panel per controller (and the bound, the run without MHSG) with this index
        meths = [m for m in ("none", "paper", "limit_aware", "bound")
                 if any(f"{m}.{key}" in (r.get("row") or {}) for r in recs)
                 and (m != "none" or key == "fuel_benefit")]
        if not meths:
            continue
        # outside pyplot: the user's matplotlib backend is never touched
        fig, axs = new_figure((5.2 * len(meths), 4.2), 1, len(meths), squeeze=False)
        vals_all = [(r.get("row") or {}).get(f"{m}.{key}") for m in meths for r in recs]
        finite = [v * scale for v in vals_all if isinstance(v, (int, float))]
        vmin, vmax = (min(finite), max(finite)) if finite else (0, 1)
        for ax, m in zip(axs[0], meths):
            z = np.array([(r.get("row") or {}).get(f"{m}.{key}", math.nan)
                          if r.get("ok") else math.nan for r in recs], dtype=float) * scale
            if len(sweep.axes) >= 2:
                (n0, u0, v0), (n1, u1, v1) = sweep.axes[0], sweep.axes[1]
                Z = z.reshape(len(v0), len(v1), -1)[:, :, 0].T
                X, Y = np.meshgrid(v0, v1)
                if len(v0) > 1 and len(v1) > 1 and np.isfinite(Z).sum() >= 4:
                    # the same levels in every panel: the controllers compare by colour
                    lv = np.linspace(vmin, vmax if vmax > vmin else vmin + 1.0, 13)
                    cs = ax.contourf(X, Y, np.ma.masked_invalid(Z), levels=lv,
                                     vmin=vmin, vmax=vmax, cmap="viridis", extend="both")
                    fig.colorbar(cs, ax=ax, label=label)
                else:
                    sc = ax.scatter(X.ravel(), Y.ravel(), c=Z.ravel(), vmin=vmin, vmax=vmax,
                                    cmap="viridis", s=80)
                    fig.colorbar(sc, ax=ax, label=label)
                for xi, yi, zi in zip(X.ravel(), Y.ravel(), Z.ravel()):
                    # labels at the edges lean inwards, so that none is cut off
                    ha = ("left" if xi == min(v0) else "right" if xi == max(v0)
                          else "center")
                    va = ("bottom" if yi == min(v1) else "top" if yi == max(v1)
                          else "center")
                    ax.annotate("x" if not np.isfinite(zi) else f"{zi:.0f}" if abs(zi) >= 10
                                else f"{zi:.1f}", (xi, yi), ha=ha, va=va,
                                fontsize=7, color="w")
                ax.set(xlabel=f"{n0} [{u0}]", ylabel=f"{n1} [{u1}]")
            else:
                n0, u0, v0 = sweep.axes[0]
                ax.plot(v0, z, "o-")
                ax.set(xlabel=f"{n0} [{u0}]", ylabel=label)
                ax.grid(alpha=0.3)
            who = {"bound": "zero-lag bound", "none": "CDA without MHSG torque"}.get(
                m, f"{m.replace('_', '-')} controller")
            ax.set_title(f"{label.split(' [')[0]}: {who}", fontsize=10)
        import textwrap
        title = f"{sweep.description or sweep.path.stem} ({', '.join(ax_names)})"
        fig.suptitle("\n".join(textwrap.wrap(title, 60 * len(meths))), fontsize=9)
        name = f"map_{key}.png"
        save(fig, out / name, layout="tight")
        files.append(name)
    return files
