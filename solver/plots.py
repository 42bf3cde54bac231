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
    from matplotlib import rc_context
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize, dpi=110)
    # titles at a fixed height above the axes: the automatic placement measures the
    # axes' tick labels at every draw (a fifth of the time of a simple figure)
    with rc_context({"axes.titley": 1.0}):
        return fig, fig.subplots(nrows, ncols, **kw)


# margins of the fixed layout, in inches: room for the tick labels and the axis label
# (left, bottom), the title (top; more with a figure title), between stacked panels
MARGINS = {"left": 0.85, "right": 0.25, "bottom": 0.6, "top": 0.42, "suptitle": 0.3,
           "hspace": 0.62, "hspace_shared": 0.42, "wspace": 0.9}


def fixed_layout(fig: Any) -> None:
    """Place the axes with fixed margins (MARGINS, in inches) instead of matplotlib's
    tight layout, which measures every text with an extra draw (about 40 % of the time
    of a figure): the figures of cdasys have the labels and titles these margins hold."""
    axes = [a for a in fig.axes if a.get_subplotspec() is not None]
    if not axes:
        return
    gs = axes[0].get_subplotspec().get_gridspec()
    nrows, ncols = gs.get_geometry()
    w, h = fig.get_size_inches()
    m = MARGINS
    top = m["top"] + (m["suptitle"] if getattr(fig, "_suptitle", None) is not None else 0)
    shared = nrows > 1 and all(not a.xaxis.get_ticklabels()[0].get_visible()
                               for a in axes if a.get_subplotspec().rowspan.stop < nrows
                               and a.xaxis.get_ticklabels())
    hs_in = m["hspace_shared"] if shared else m["hspace"]
    avail = h - m["bottom"] - top
    ax_h = max((avail - (nrows - 1) * hs_in) / nrows, 0.1)
    ax_w = max((w - m["left"] - m["right"] - (ncols - 1) * m["wspace"]) / ncols, 0.1)
    fig.subplots_adjust(left=m["left"] / w, right=1 - m["right"] / w,
                        bottom=m["bottom"] / h, top=1 - top / h,
                        hspace=hs_in / ax_h, wspace=m["wspace"] / ax_w)


def save(fig: Any, path: Path, layout: str = "fixed") -> Path:
    """Lay out (`fixed`: `fixed_layout`; `tight`: matplotlib's) and write a figure (PNG)
    through a temporary name renamed at the end."""
    from .store import atomic_path
    if layout == "tight":
        fig.set_layout_engine("tight")
    else:
        fixed_layout(fig)
    for ax in fig.axes:
        _quick_best_legend(ax.get_legend())
    fmt = Path(path).suffix.lstrip(".") or "png"
    # PNG deflate level 3: in half the time of the default level 6, files up to 20 %
    # larger (about 5 % for the plots of an engine run)
    kw = {"pil_kwargs": {"compress_level": 3}} if fmt == "png" else {}
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, format=fmt, **kw)
    return Path(path)


BEST_LEGEND_POINTS = 2000


def _quick_best_legend(leg: Any) -> None:
    """A legend at loc="best" is placed where it covers the fewest points of the lines;
    matplotlib counts every point (40,000 a trace over a run: about 40 % of the time of
    such a figure). Here it counts every k-th, at most BEST_LEGEND_POINTS a line: the
    same choice but where two places are nearly as good."""
    orig = getattr(leg, "_auto_legend_data", None)
    if orig is None or getattr(leg, "_loc", None) != 0:
        return
    from matplotlib.path import Path as MPath

    def thinned(renderer: Any) -> Any:
        bboxes, lines, offsets = orig(renderer)
        out = []
        for p in lines:
            v = p.vertices
            k = -(-len(v) // BEST_LEGEND_POINTS)
            out.append(p if k <= 1 or p.codes is not None else
                       MPath(np.concatenate([v[::k], v[-1:]])))
        return bboxes, out, offsets
    leg._auto_legend_data = thinned


def plain_log_formatter(**kw: Any) -> Any:
    """A LogFormatter(**kw) whose labels are plain numbers (0.6, 20, 100): easier to read
    on an engine's log p - log V than 10^2, and drawn without mathtext."""
    from matplotlib.ticker import LogFormatter

    class PlainLogFormatter(LogFormatter):
        def __call__(self, x: float, pos: Any = None) -> str:
            return f"{x:g}" if super().__call__(x, pos) else ""
    return PlainLogFormatter(**kw)


def preload() -> None:
    """Import what drawing a figure needs (matplotlib's Figure and Agg canvas, the font
    list, warm text caches): about 1.5 s, done once in a process that forks plot
    processes for several runs (each would import it again), or ahead of the time
    that counts, before a run rather than after it. Once a process."""
    import io
    global _PRELOADED
    if _PRELOADED:
        return

    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    fig, ax = new_figure((2, 1.5))      # and the fonts and text caches warmed
    ax.plot([0, 1], [0, 1], label="x [N*m]")
    ax.set(title="cycle", xlabel="crank angle [deg]")
    ax.legend()
    fig.savefig(io.BytesIO(), format="png")
    _PRELOADED = True


_PRELOADED = False


def draw_in_processes(jobs: list[tuple[str, Any]], processes: int | None = None
                      ) -> Any:
    """Start plot jobs `(name, fn)` (fn() draws and returns the file names written) in
    forked child processes (one a core) that take the next job as they finish one; a
    handle for `finish_drawing`, or None where fork is not available (the caller draws
    them itself). Each child sends its results through a pipe of its own: a child that
    dies loses only the job it was drawing (drawn again by `finish_drawing`).

    Not in a daemonic process (a Dask worker, a multiprocessing pool's: they may not
    have children) nor in one with other threads (a notebook's kernel; a fork copies
    only the calling thread, locks held by the others stay locked in the child)."""
    import multiprocessing as mp
    import threading
    if not jobs or "fork" not in mp.get_all_start_methods() or \
            mp.current_process().daemon or threading.active_count() > 1:
        return None
    ctx = mp.get_context("fork")
    from .cores import available_cores
    n = max(1, min(processes or available_cores(), len(jobs)))
    nxt = ctx.Value("i", 0)

    def child(conn: Any) -> None:
        while True:
            with nxt.get_lock():
                i = nxt.value
                nxt.value += 1
            if i >= len(jobs):
                break
            name, fn = jobs[i]
            try:
                conn.send((i, list(fn() or []), None))
            except KeyboardInterrupt:
                break
            except BaseException as exc:  # noqa: BLE001 - reported by the parent
                conn.send((i, [], f"{name}: {type(exc).__name__}: {exc}"))
        conn.close()
    procs, conns = [], []
    for _ in range(n):
        r, w = ctx.Pipe(duplex=False)
        p = ctx.Process(target=child, args=(w,), daemon=True)
        p.start()
        w.close()
        procs.append(p)
        conns.append(r)
    return procs, conns, jobs


def finish_drawing(handle: Any) -> tuple[list[str], list[str]]:
    """Wait for `draw_in_processes`: (files in the order of the jobs, errors). A job
    whose process died is drawn here."""
    from multiprocessing.connection import wait
    procs, conns, jobs = handle
    done: dict[int, tuple[list[str], str | None]] = {}
    open_ = list(conns)
    while open_:
        for c in wait(open_):
            try:
                i, files, err = c.recv()
                done[i] = (files, err)
            except (EOFError, OSError):     # the child has finished (or died)
                open_.remove(c)
                c.close()
    for p in procs:
        p.join()
    files: list[str] = []
    errors: list[str] = []
    for i, (name, fn) in enumerate(jobs):
        if i not in done:
            try:
                done[i] = (list(fn() or []), None)
            except Exception as exc:  # noqa: BLE001 - a plot must never lose the results
                done[i] = ([], f"{name}: {type(exc).__name__}: {exc}")
        files += done[i][0]
        if done[i][1]:
            errors.append(done[i][1])
    return files, errors


def abort_drawing(handle: Any, folder: Path) -> None:
    """Stop the processes of `draw_in_processes` (an interrupt while writing) and remove
    the temporary file a figure being written left in `folder`."""
    if handle is None:
        return
    procs = handle[0]
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)
        for tmp in Path(folder).glob(f".*.{p.pid}.tmp"):
            tmp.unlink(missing_ok=True)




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
