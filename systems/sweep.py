"""Sweeps over operating points: each point a full run (the model's MHSG study when it has
one), local processes by default or a Dask cluster, nothing lost.

A sweep file::

    description: CDA map of the MHSG control result (the paper's Fig. 18)
    model: ../cda.yaml                 # relative to this file
    grid:                              # the product of these lists
      speed: "[1000, 1500, 2000, 2500, 3000] rpm"   # netlist parameters or comp.param
      bmep: "[2, 3, 4, 5] bar"
    set: {experiment.cycles: 60}       # overrides for every point (optional)

Every point's result is written when it finishes (`points/<key>.json`, atomically) and its
run folders go to `points/<key>/`; a failed point is recorded with its error and the
sweep goes on; running the sweep again computes only the points without a result (or
whose settings changed); Ctrl-C or a killed worker keeps every finished point. The table
`sweep.csv` is assembled from the point files in grid order, so a resumed sweep gives
the same table as an uninterrupted one.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cdasys.components import units as U

from .yamlio import LDict, NetlistError

SWEEP_KEYS = {"description", "model", "grid", "set", "methods"}
# the columns of the table per controller (from the study's indices)
INDEX_COLUMNS = [("torque_deviation_reduction", "1"), ("peak_to_peak_reduction", "1"),
                 ("mhsg_average_power", "kW"), ("torque_deviation", "N*m"),
                 ("peak_to_peak", "N*m"), ("mhsg_within_limits", "-")]
ENGINE_COLUMNS = [("BMEP", "bar"), ("BSFC", "g/kWh"), ("converged", "-")]


@dataclass
class Sweep:
    """A parsed sweep file: the model, the grid axes (name, unit, values) and the
    overrides every point shares."""

    path: Path
    model: Path
    axes: list[tuple[str, str, list[float]]]
    common: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    where: dict[str, str] = field(default_factory=dict)

    def points(self) -> list[dict[str, Any]]:
        """The grid points in order (the last axis fastest): {name: (value, unit)}."""
        out = []
        for combo in itertools.product(*[vals for _, _, vals in self.axes]):
            out.append({name: (v, unit) for (name, unit, _), v in zip(self.axes, combo)})
        return out

    def overrides(self, point: dict[str, Any]) -> dict[str, Any]:
        """The overrides of one point, each with the sweep file's line (for messages)."""
        from .netlist import At
        ov = {k: At(v, self.where[k]) if k in self.where else v
              for k, v in self.common.items()}
        for name, (v, unit) in point.items():
            val = f"{v!r} {unit}" if unit not in ("", "1") else v
            ov[name] = At(val, self.where.get(f"grid.{name}", str(self.path)))
        return ov

    def settings_hash(self) -> str:
        """What a finished point depends on besides its coordinates: the model files,
        the shared overrides and the cdasys code."""
        h = hashlib.sha256()
        h.update(json.dumps(self.common, sort_keys=True, default=str).encode())
        h.update(str(self.model).encode())
        folder = self.model.parent
        for f in sorted(folder.rglob("*.yaml")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
        h.update(code_hash().encode())
        return h.hexdigest()[:16]


def code_hash() -> str:
    """A hash of cdasys's own source (components, solver, systems): a point computed by
    other code is computed again."""
    import cdasys.components
    import cdasys.solver
    import cdasys.systems
    h = hashlib.sha256()
    for mod in (cdasys.components, cdasys.solver, cdasys.systems):
        for d in mod.__path__:
            for f in sorted(Path(d).rglob("*.py")):
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def point_key(point: dict[str, Any]) -> str:
    parts = []
    for name, (v, unit) in point.items():
        u = unit.replace("*", "").replace("/", "per").replace("^", "")
        parts.append(f"{name}={v:g}{u}")
    return "_".join(parts).replace(" ", "")


def load_sweep(path: str | Path) -> Sweep:
    from .netlist import load_sections
    p = Path(path)
    doc = load_sections(p, SWEEP_KEYS, "a sweep file is a mapping with model: and grid:",
                        "sweep section")
    if "model" not in doc or not isinstance(doc["model"], str):
        raise NetlistError("the sweep names no model", f"{path}:1",
                           "add model: <netlist file>, relative to the sweep file")
    model = (p.parent / doc["model"]).resolve()
    if not model.exists():
        raise NetlistError(f"model file '{doc['model']}' not found", doc.where("model"),
                           f"the path is relative to {p.parent}/")
    grid = doc.get("grid")
    if not isinstance(grid, dict) or not grid:
        raise NetlistError("the sweep has no grid", doc.where("grid") if "grid" in doc
                           else f"{path}:1", 'write grid: {speed: "[1000, 2000] rpm"}')
    axes = []
    wheres: dict[str, str] = {}
    for name, raw in grid.items():
        where = grid.where(name) if isinstance(grid, LDict) else f"{path}:?"
        wheres[f"grid.{name}"] = where
        try:
            if isinstance(raw, list):
                qs = [U.parse_quantity(x) for x in raw]
                units = {u for _, u in qs}
                if len(units) != 1:
                    raise NetlistError(f"grid.{name}: values in different units "
                                       f"({', '.join(sorted(map(str, units)))})", where,
                                       "write them in one unit")
                mags = [float(m) for m, _ in qs]
                unit = str(qs[0][1])
            else:
                mag, unit = U.parse_quantity(raw)
                mags = [float(x) for x in (mag if hasattr(mag, "__len__") else [mag])]
                unit = str(unit)
        except U.UnitError as exc:
            raise NetlistError(f"grid.{name}: {exc}", where) from None
        if not mags:
            raise NetlistError(f"grid.{name} is empty", where)
        axes.append((str(name), unit if unit not in ("", "1") else "1", mags))
    sets = doc.get("set") or {}
    if not isinstance(sets, dict):
        raise NetlistError("set: must be a mapping of NAME: VALUE", doc.where("set"))
    common = dict(sets)
    for k in sets:
        wheres[k] = sets.where(k) if isinstance(sets, LDict) else f"{path}:?"
    if doc.get("methods"):
        common["__methods__"] = list(doc["methods"])
    return Sweep(p, model, axes, common, str(doc.get("description") or ""), wheres)


# -- one point ------------------------------------------------------------------------

def run_point(model: str, overrides: dict[str, Any], folder: str) -> dict[str, Any]:
    """Run one operating point (in a worker process): the model's MHSG study when it has
    one, else a single run. Returns the row of the table; never raises (an error is a
    row with `error`)."""
    t0 = time.perf_counter()
    ov = dict(overrides)
    methods = ov.pop("__methods__", None)
    try:
        from .model import load
        m = load(model, ov)
        row: dict[str, Any] = {}
        units: dict[str, str] = {}
        if m.doc.get("study"):
            from .study import run_mhsg_study
            s = run_mhsg_study(model, Path(folder), ov, methods=methods, progress=False)
            for meth, idx in s["controllers"].items():
                for k, u in INDEX_COLUMNS:
                    if k in idx:
                        row[f"{meth}.{k}"] = idx[k]["value"]
                        units[f"{meth}.{k}"] = u
            eng = (s.get("engine") or {}).get("none") or {}
        else:
            from .run import write_run
            res = m.simulate(progress=False)
            write_run(m, res, Path(folder))
            eng = res.summary.get("engine") or {}
            if not eng:     # not an engine: the final value of each summary figure
                for n, f in (res.summary.get("figures") or {}).items():
                    row[f"{n}.final"] = f["final"]
                    units[f"{n}.final"] = f["unit"]
        for k, u in ENGINE_COLUMNS:
            if k in eng:
                row[f"engine.{k}"] = eng[k]["value"] if isinstance(eng[k], dict) else eng[k]
                units[f"engine.{k}"] = u
        return {"ok": True, "row": row, "units": units,
                "wall_time": time.perf_counter() - t0}
    except KeyboardInterrupt:
        raise
    except BaseException as exc:   # noqa: BLE001 - a failed point is a result, not a crash
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return {"ok": False, "error": f"{type(exc).__name__}: {msg}",
                "trace": traceback.format_exc(limit=6), "wall_time": time.perf_counter() - t0}


# -- the sweep --------------------------------------------------------------------------

class Progress:
    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.total, self.done, self.failed = total, done, 0
        self.enabled = enabled and sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.new = 0

    def tick(self, ok: bool) -> None:
        self.done += 1
        self.new += 1
        self.failed += 0 if ok else 1
        self.show()

    def show(self) -> None:
        el = time.perf_counter() - self.t0
        left = self.total - self.done
        eta = el / self.new * left if self.new else float("nan")
        n = 30
        k = int(n * self.done / max(self.total, 1))
        line = (f"\r  [{'#' * k}{'.' * (n - k)}] {self.done}/{self.total} points"
                f"{f', {self.failed} failed' if self.failed else ''}, {el:.0f} s"
                f"{f', about {eta:.0f} s left' if left and self.new else ''}")
        if self.enabled:
            sys.stderr.write(line)
            sys.stderr.flush()
        else:
            print(line.strip(), flush=True)

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(path.suffix + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1, default=str) + "\n")
    os.replace(tmp, path)


def plan(sweep: Sweep, out: Path, retry_failed: bool = False
         ) -> tuple[list[dict[str, Any]], list[int]]:
    """The points and the indices of those still to compute (no result, a result from
    other settings, or a failure when `retry_failed`)."""
    pts = sweep.points()
    h = sweep.settings_hash()
    todo = []
    for i, pt in enumerate(pts):
        f = out / "points" / f"{point_key(pt)}.json"
        if f.exists():
            try:
                old = json.loads(f.read_text())
            except (OSError, ValueError):
                old = {}
            if old.get("settings") == h and (old.get("ok") or not retry_failed):
                continue
        todo.append(i)
    return pts, todo


def run_sweep(sweep: Sweep, out: Path, jobs: int = 0, scheduler: str | None = None,
              progress: bool = True, retry_failed: bool = False,
              log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the points still missing, write each as it finishes, assemble the table and
    the maps. Returns {computed, reused, failed, interrupted, table}."""
    (out / "points").mkdir(parents=True, exist_ok=True)
    pts, todo = plan(sweep, out, retry_failed)
    h = sweep.settings_hash()
    log(f"  {len(pts)} points, {len(pts) - len(todo)} done before, {len(todo)} to run"
        + (f" on {scheduler}" if scheduler else
           f" on {jobs or min(len(todo), os.cpu_count() or 1) or 1} local processes"))
    prog = Progress(len(pts), len(pts) - len(todo), progress)
    computed: list[int] = []
    interrupted = False

    def finished(i: int, res: dict[str, Any]) -> None:
        pt = pts[i]
        rec = {"point": {k: {"value": v, "unit": u} for k, (v, u) in pt.items()},
               "settings": h, "model": str(sweep.model), **res}
        _write_json(out / "points" / f"{point_key(pt)}.json", rec)
        computed.append(i)
        prog.tick(bool(res.get("ok")))
        if not res.get("ok"):
            log(f"\n  point {point_key(pt)} failed: {res.get('error')}")

    def args(i: int) -> tuple[str, dict[str, Any], str]:
        return (str(sweep.model), sweep.overrides(pts[i]),
                str(out / "points" / point_key(pts[i])))

    try:
        if todo and scheduler:
            _run_dask(scheduler, todo, args, finished)
        elif todo:
            _run_local(jobs or min(len(todo), os.cpu_count() or 1), todo, args, finished)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        prog.close()
    table = write_table(sweep, out)
    files = [] if interrupted else write_maps(sweep, out)
    failed = [point_key(pts[i]) for i in range(len(pts))
              if not _read_point(out, pts[i]).get("ok", False)]
    return {"computed": len(computed), "reused": len(pts) - len(todo), "failed": failed,
            "interrupted": interrupted, "table": table, "plots": files, "points": len(pts)}


def _run_local(jobs: int, todo: list[int], args: Callable[[int], tuple],
               finished: Callable[[int, dict], None]) -> None:
    """A process pool; a worker that dies (killed, out of memory) costs only its point,
    which is run again in a fresh pool, once."""
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    remaining = list(todo)
    tries: dict[int, int] = {}
    while remaining:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as ex:
            futs: dict[Future, int] = {ex.submit(run_point, *args(i)): i for i in remaining}
            remaining = []
            pending = set(futs)
            broken = False
            try:
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in done:
                        i = futs[f]
                        try:
                            finished(i, f.result())
                        except BrokenProcessPool:
                            broken = True
                            tries[i] = tries.get(i, 0) + 1
                            if tries[i] > 1:
                                finished(i, {"ok": False, "error": "the worker process "
                                             "died twice on this point"})
                            else:
                                remaining.append(i)
            except KeyboardInterrupt:
                # stop the workers now; the pool's manager thread then reports the lost
                # processes, which is expected here and not shown
                import threading

                from .parallel import stop_pool
                threading.excepthook = lambda _args: None
                stop_pool(ex)
                raise
            if broken:
                remaining += [futs[f] for f in pending]


def _run_dask(address: str, todo: list[int], args: Callable[[int], tuple],
              finished: Callable[[int, dict], None]) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise NetlistError("--scheduler needs Dask: pip install 'dask[distributed]'",
                           None) from None
    with Client(address, timeout="30s") as client:
        futs = {client.submit(run_point, *args(i), pure=False, key=f"cdasys-point-{i}-"
                              f"{time.time_ns()}"): i for i in todo}
        try:
            for f in as_completed(list(futs)):
                i = futs[f]
                try:
                    res = f.result()
                except Exception as exc:   # noqa: BLE001 - the cluster lost the task
                    res = {"ok": False, "error": f"on the cluster: {exc}"}
                finished(i, res)
        except KeyboardInterrupt:
            client.cancel(list(futs))
            raise


def _read_point(out: Path, pt: dict[str, Any]) -> dict[str, Any]:
    f = out / "points" / f"{point_key(pt)}.json"
    try:
        return json.loads(f.read_text())
    except (OSError, ValueError):
        return {}


def write_table(sweep: Sweep, out: Path) -> Path:
    """sweep.csv: a row per grid point (in grid order), the point's coordinates, each
    controller's indices, the engine's BMEP and BSFC, status and error."""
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
        ("mhsg_average_power", "MHSG average power [kW]", 1.0)]


def write_maps(sweep: Sweep, out: Path) -> list[str]:
    """The paper's Fig. 18: maps over the first two grid axes of the torque deviation
    reduction, the peak-to-peak reduction and the MHSG average power, one panel per
    controller (a line plot for a one-axis sweep)."""
    import numpy as np

    from cdasys.solver.plots import new_figure, save
    pts = sweep.points()
    recs = [_read_point(out, pt) for pt in pts]
    meths = [m for m in ("paper", "limit_aware")
             if any(f"{m}.torque_deviation_reduction" in (r.get("row") or {}) for r in recs)]
    if not meths:
        return []
    files = []
    ax_names = [a[0] for a in sweep.axes]
    for key, label, scale in MAPS:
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
            ax.set_title(f"{label.split(' [')[0]}: {m.replace('_', '-')} controller",
                         fontsize=10)
        import textwrap
        title = f"{sweep.description or sweep.path.stem} ({', '.join(ax_names)})"
        fig.suptitle("\n".join(textwrap.wrap(title, 60 * len(meths))), fontsize=9)
        name = f"map_{key}.png"
        save(fig, out / name, layout="tight")
        files.append(name)
    return files
