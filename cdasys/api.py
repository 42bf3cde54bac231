"""The public Python API (also importable as `cdasys.load`, `cdasys.run`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cdasys.solver.results import Result
from cdasys.systems.model import Model, load

__all__ = ["Model", "load", "run"]


def run(path: str | Path, out: str | Path | None = None,
        overrides: dict[str, Any] | None = None, csv: str | None = None,
        mat: bool = False, **settings: Any) -> Result:
    """Load, simulate and (if `out` is given) write the run folder (results.nc, and
    timeseries.csv / timeseries.mat when asked); returns the result."""
    from cdasys.systems.run import run_model
    return run_model(load(path, overrides), out, csv=csv, mat=mat, **settings)
