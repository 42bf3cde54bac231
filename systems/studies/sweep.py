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

import hashlib
import itertools
import json
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cdasys.components import units as U

from ..yamlio import LDict, NetlistError
from .sweep_point import ENGINE_COLUMNS, INDEX_COLUMNS, run_point  # noqa: F401

SWEEP_KEYS = {"description", "model", "grid", "set", "methods", "reference"}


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
    #: a second model run at every point (e.g. normal mode for a CDA map): its BSFC,
    #: and each controller's fuel benefit against it
    reference: Path | None = None

    def points(self) -> list[dict[str, Any]]:
        """The grid points in order (the last axis fastest): {name: (value, unit)}."""
        out = []
        for combo in itertools.product(*[vals for _, _, vals in self.axes]):
            out.append({name: (v, unit) for (name, unit, _), v in zip(self.axes, combo)})
        return out

    def overrides(self, point: dict[str, Any]) -> dict[str, Any]:
        """The overrides of one point, each with the sweep file's line (for messages)."""
        from ..netlist import At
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
        h.update(str(self.reference).encode())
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
    from ..netlist import load_sections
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
    ref = None
    if doc.get("reference") is not None:
        if not isinstance(doc["reference"], str) or \
                not (p.parent / doc["reference"]).exists():
            raise NetlistError(f"reference model '{doc['reference']}' not found",
                               doc.where("reference"),
                               f"the path is relative to {p.parent}/")
        ref = (p.parent / doc["reference"]).resolve()
    return Sweep(p, model, axes, common, str(doc.get("description") or ""), wheres, ref)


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

    def args(i: int) -> tuple[str, dict[str, Any], str, str | None]:
        return (str(sweep.model), sweep.overrides(pts[i]),
                str(out / "points" / point_key(pts[i])),
                str(sweep.reference) if sweep.reference else None)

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


from .sweep_table import read_table, write_maps, write_table  # noqa: E402,F401
