"""A run: simulate a model and write its run folder.

    <out>/results.nc       every output signal (netCDF4/HDF5, compressed, lossless;
                           cdasys.open_result, xarray.open_dataset)
    <out>/summary.json     status, provenance, counts, timings, figures with units
    <out>/*.png            the netlist's plots: (or one per unit of signal)
    <out>/cylinders.csv    per-cylinder indices of the last cycle (engine runs)
    <out>/timeseries.csv   on request (--csv): a column per signal, unit in the header
    <out>/timeseries.mat   on request (--mat): the dsres .mat of Modelica tools

A run folder is reserved when the run starts (created atomically: two runs never share
one) and never overwritten. Every file is written under a temporary name and renamed
when complete. When the simulation fails or is interrupted, everything computed before
is written all the same, and summary.json says `status: failed` or `interrupted` with
the reason.
"""

from __future__ import annotations

import fnmatch
import logging
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from cdasys.solver.plots import default_plots, plot_signals
from cdasys.solver.results import Result, quantity
from cdasys.solver.simulate import SimulationError, SimulationInterrupted

from .model import Model

log = logging.getLogger("cdasys")


class RunFolderError(ValueError):
    """A run folder that cannot be used (not empty, not writable)."""


def reserve_run_dir(base: Path) -> Path:
    """Create and return `base`, or `base-2`, `base-3`, ... (the first that does not
    exist): created atomically, so that two runs started together never share one."""
    base = Path(base)
    try:
        base.parent.mkdir(parents=True, exist_ok=True)
        k = 1
        while True:
            cand = base if k == 1 else Path(f"{base}-{k}")
            try:
                cand.mkdir()
                return cand
            except FileExistsError:
                k += 1
    except PermissionError as exc:
        raise RunFolderError(f"cannot create a run folder {base}: permission denied "
                             f"({exc.filename})") from None


new_run_dir = reserve_run_dir


def use_run_dir(path: Path, force: bool = False) -> Path:
    """A folder given with --out: created if new; refused when it holds files, unless
    `force` (the files of the earlier run listed in its summary.json are removed);
    checked for writing before any simulation."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise RunFolderError(f"--out {path}: a file of that name exists (give a folder)")
    if path.is_dir() and any(path.iterdir()):
        if not force:
            raise RunFolderError(f"--out {path}: the folder is not empty (runs are never "
                                 "overwritten: give a new folder, or --force to write "
                                 "into this one)")
        _remove_earlier_run(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFolderError(f"cannot create the run folder {path}: "
                             f"{exc.strerror or exc}") from None
    check_writable(path)
    return path


def check_writable(folder: Path) -> None:
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".cdasys-probe-"):
            pass
    except OSError as exc:
        raise RunFolderError(f"cannot write to the run folder {folder}: "
                             f"{exc.strerror or exc}") from None


def _remove_earlier_run(folder: Path) -> None:
    import json
    try:
        files = json.loads((folder / "summary.json").read_text()).get("files", [])
    except (OSError, ValueError):
        files = []
    for f in [*files, "summary.json"]:
        p = folder / str(f)
        if p.parent == folder and p.is_file():
            p.unlink()


def figures(res: Result, names: list[str]) -> dict[str, Any]:
    out = {}
    for n in names:
        if n not in res:
            continue
        v = res[n]
        out[n] = {"final": float(v[-1]), "min": float(np.min(v)), "max": float(np.max(v)),
                  "mean": float(np.mean(v)), "unit": res.unit(n)}
    return out


def csv_names(res: Result, csv: str | None) -> list[str] | None:
    """The signals of --csv: all ("*" or empty) or those matching the comma-separated
    names and patterns."""
    if not csv or csv.strip() == "*":
        return None
    pats = [p.strip() for p in csv.split(",") if p.strip()]
    names = [n for n in res.names() if any(fnmatch.fnmatchcase(n, p) for p in pats)]
    if not names:
        raise RunFolderError(f"--csv {csv}: no signal matches (signals: "
                             f"{', '.join(res.names()[:8])}, ...)")
    return names


def write_run(model: Model, res: Result, out: Path, csv: str | None = None,
              mat: bool = False) -> Path:
    """Write the run folder: results.nc, plots, summary.json (and CSV, .mat if asked).
    Interrupted while writing: no file is left half-written, summary.json says so."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    files: list[str] = []
    doing = "results.nc"
    plotting = None
    try:
        log.info("writing %s/ (%d signals x %d samples)", out, len(res.names()),
                 len(res.time))
        plotting = _start_plots(model, res, out)   # in child processes when it can
        res.write_store(out / "results.nc")
        files.append("results.nc")
        t_store = time.perf_counter() - t0
        if csv is not None:
            doing = "timeseries.csv"
            res.write_csv(out / doing, csv_names(res, csv))
            files.append(doing)
        if mat:
            doing = "timeseries.mat"
            res.write_mat(out / doing)
            files.append(doing)
        doing = "the plots"
        t1 = time.perf_counter()
        files += _finish_plots(plotting, model, res, out)
        t_plots = time.perf_counter() - t1
        if res.summary.get("cylinders"):
            from .report import write_cylinder_table
            write_cylinder_table(res.summary["cylinders"], out / "cylinders.csv")
            files.append("cylinders.csv")
    except KeyboardInterrupt:
        from cdasys.solver.plots import abort_drawing
        abort_drawing(plotting, out)
        res.summary["status"] = "interrupted"
        res.summary["reason"] = f"interrupted while writing {doing}; the files listed " \
                                "are complete"
        _finish_summary(model, res, out, files)
        raise
    wr = quantity(time.perf_counter() - t0, "s")
    # the store's writing, and the wait for the plots (drawn meanwhile) after it
    wr["of_which"] = {"results.nc": round(t_store, 4), "waiting_for_plots": round(t_plots, 4)}
    res.summary.setdefault("timings", {})["writing"] = wr
    log.debug("wrote %s/ in %.2f s (results.nc %.2f s, then %.2f s waiting for the "
              "plots)", out, wr["value"], t_store, t_plots)
    _finish_summary(model, res, out, files)
    return out


def _finish_summary(model: Model, res: Result, out: Path, files: list[str]) -> None:
    fig_names = list(model.doc.get("summary") or []) if isinstance(
        model.doc.get("summary"), list) else res.names()[:50]
    res.summary.setdefault("figures", figures(res, fig_names))
    res.summary["plots"] = [f for f in files if f.endswith(".png")]
    res.summary["files"] = files + ["summary.json"]
    res.write_summary(out / "summary.json")


def _start_plots(model: Model, res: Result, out: Path) -> Any:
    """Start drawing the plots in forked child processes (one a core, each taking the
    next figure when done) while this one writes the results; None where fork is not
    available."""
    from cdasys.solver.plots import draw_in_processes
    return draw_in_processes(plot_jobs(model, res, out))


def _finish_plots(plotting: Any, model: Model, res: Result, out: Path) -> list[str]:
    if plotting is None:
        return _plots(model, res, out)
    from cdasys.solver.plots import finish_drawing
    files, errors = finish_drawing(plotting)
    if errors:
        res.summary.setdefault("plot_errors", []).extend(errors)
    return files


def plot_jobs(model: Model, res: Result, out: Path) -> list[tuple[str, Any]]:
    """The run's plots as jobs (name, fn() -> files written): the netlist's plots: (or
    one per unit of signal), then the engine plots."""
    specs = list(model.doc.get("plots") or []) or default_plots(res)
    jobs: list[tuple[str, Any]] = []
    for i, spec in enumerate(specs):
        if not isinstance(spec, dict):
            continue
        fname = spec.get("file") or f"plot_{i + 1}.png"
        jobs.append((fname, lambda spec=spec, fname=fname:
                     [plot_signals(res, dict(spec), out / fname).name]))
    from .report_plots import engine_plot_jobs
    try:
        jobs += engine_plot_jobs(model, res, out)
    except Exception as exc:  # a plot must never lose the results
        res.summary.setdefault("plot_errors", []).append(f"engine plots: {exc}")
    return jobs


def _plots(model: Model, res: Result, out: Path) -> list[str]:
    files = []
    for name, fn in plot_jobs(model, res, out):
        try:
            files += fn()
        except Exception as exc:  # a plot must never lose the results
            res.summary.setdefault("plot_errors", []).append(f"{name}: {exc}")
    return files


def simulate_run(model: Model, command: list[str] | None = None, **settings: Any
                 ) -> tuple[Result, SimulationError | None]:
    """Simulate; the result (partial after a failure or an interrupt) with its summary
    (status, reason, provenance), and the error if there was one."""
    from .provenance import provenance
    sim = model.simulator(**settings)
    err: SimulationError | None = None
    try:
        res = sim.run()
        status = "completed"
    except SimulationError as exc:
        if exc.result is None:
            raise
        err, res = exc, exc.result
        status = "interrupted" if isinstance(exc, SimulationInterrupted) else "failed"
    head: dict[str, Any] = {"status": status}
    if err is not None:
        head["reason"] = str(err)
    head["provenance"] = provenance(model, sim, command)
    try:
        head.update(model.run_summary(sim, res))
    except Exception as exc:  # noqa: BLE001 - a partial run's summary must not lose it
        if err is None:
            raise
        head["summary_error"] = f"{type(exc).__name__}: {exc}"
    res.summary = {**head, **{k: v for k, v in res.summary.items() if k not in head}}
    return res, err


def run_model(model: Model, out: str | Path | None = None, csv: str | None = None,
              mat: bool = False, command: list[str] | None = None,
              **settings: Any) -> Result:
    """Simulate and write the run folder (if `out` is given); on a failure or an
    interrupt the partial result is written and the SimulationError re-raised with the
    folder in `.out`."""
    res, err = simulate_run(model, command, **settings)
    if out is not None:
        write_run(model, res, Path(out), csv=csv, mat=mat)
    if err is not None:
        err.out = out  # type: ignore[attr-defined]
        raise err
    return res


__all__ = ["run_model", "write_run", "reserve_run_dir", "use_run_dir", "new_run_dir",
           "quantity", "RunFolderError", "simulate_run"]
