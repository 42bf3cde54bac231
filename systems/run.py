"""A run: simulate a model and write its run folder.

    <out>/timeseries.csv   a column per signal, unit in the header
    <out>/timeseries.mat   the same for MATLAB (names with _ for . and [])
    <out>/summary.json     counts, timings, real-time factor, figures with units
    <out>/*.png            the netlist's plots: (or one per unit of signal)

A run folder is never overwritten: a new one gets a numbered suffix. When the simulation
fails, everything computed before the failure is written all the same.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components import units as U
from cdasys.solver.plots import default_plots, plot_signals
from cdasys.solver.results import Result, quantity
from cdasys.solver.simulate import SimulationError

from .model import Model


def new_run_dir(base: Path) -> Path:
    """`base`, or `base-2`, `base-3`, ... if it exists: a run never overwrites another."""
    if not base.exists():
        return base
    k = 2
    while Path(f"{base}-{k}").exists():
        k += 1
    return Path(f"{base}-{k}")


def figures(res: Result, names: list[str]) -> dict[str, Any]:
    out = {}
    for n in names:
        if n not in res:
            continue
        v = res[n]
        u = res.unit(n)
        out[n] = {"final": float(v[-1]), "min": float(np.min(v)), "max": float(np.max(v)),
                  "mean": float(np.mean(v)), "unit": _short(u)}
    return out


def _short(u: str) -> str:
    """The SI unit of u in short symbols (kg*m^2/s^2)."""
    if u in ("1", ""):
        return "1"
    try:
        return format(U.unit(str(U.base_unit(u))), "~C").replace("**", "^") or "1"
    except U.UnitError:
        return U.pretty(str(U.base_unit(u)))


def write_run(model: Model, res: Result, out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    names = res.names()
    res.write_csv(out / "timeseries.csv", names)
    res.write_mat(out / "timeseries.mat", names)
    fig_names = list(model.doc.get("summary") or []) if isinstance(
        model.doc.get("summary"), list) else names[:50]
    res.summary.setdefault("figures", figures(res, fig_names))
    specs = list(model.doc.get("plots") or []) or default_plots(res)
    files = []
    for i, spec in enumerate(specs):
        if not isinstance(spec, dict):
            continue
        fname = spec.get("file") or f"plot_{i + 1}.png"
        try:
            files.append(plot_signals(res, dict(spec), out / fname).name)
        except Exception as exc:  # a plot must never lose the results
            res.summary.setdefault("plot errors", []).append(f"{fname}: {exc}")
    from .report import engine_plots, write_cylinder_table
    try:
        files += engine_plots(model, res, out)
    except Exception as exc:  # a plot must never lose the results
        res.summary.setdefault("plot errors", []).append(f"engine plots: {exc}")
    if res.summary.get("cylinders"):
        write_cylinder_table(res.summary["cylinders"], out / "cylinders.csv")
    res.summary["plots"] = files
    res.write_summary(out / "summary.json")
    return out


def run_model(model: Model, out: str | Path | None = None, **settings: Any) -> Result:
    """Simulate and write the run folder (if `out` is given); on a failure the partial
    result is written and the SimulationError re-raised with the folder in `.out`."""
    sim = model.simulator(**settings)
    try:
        res = sim.run()
    except SimulationError as err:
        if err.result is not None:
            res = err.result
            res.summary.update(model.run_summary(sim, res))
            res.summary["failed"] = str(err)
            if out is not None:
                err.out = write_run(model, res, Path(out))  # type: ignore[attr-defined]
        raise
    res.summary.update(model.run_summary(sim, res))
    if out is not None:
        write_run(model, res, Path(out))
    return res


__all__ = ["run_model", "write_run", "new_run_dir", "quantity"]
