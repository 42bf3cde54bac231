"""Simulation results: signals by name, on a time grid and on a crank-angle grid; views
as xarray and pandas; the files of a run folder (results.nc, and on request
timeseries.csv and the dsres timeseries.mat)."""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components import units as U


@dataclass
class Result:
    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    angle: np.ndarray | None = None
    descriptions: dict[str, str] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    failed: str | None = None
    #: signals the run computed for its own report (the accounts' integrals), readable
    #: here (`res[name]`) but not among `names()`, so not written to results.nc, the CSV
    #: or the .mat unless the experiment's outputs ask for them
    internal: set[str] = field(default_factory=set)

    # -- access ---------------------------------------------------------------------
    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            import difflib
            close = difflib.get_close_matches(name, list(self.signals), n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise KeyError(f"no signal '{name}' in the results{hint}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.signals

    def names(self) -> list[str]:
        """The signals of the run's outputs (without its internal ones)."""
        return [n for n in self.signals if n not in self.internal]

    def unit(self, name: str) -> str:
        return self.units.get(name, "1")

    def get(self, name: str, unit: str | None = None) -> np.ndarray:
        """A signal, converted to `unit` if given (values are held in SI)."""
        v = self[name]
        if unit is None:
            return v
        if not U.same_dimension(self.unit(name), unit):
            raise ValueError(f"{name} is in {self.unit(name)}, not convertible to {unit}")
        return U.from_si(v, unit)

    @property
    def crank_angle_deg(self) -> np.ndarray | None:
        return None if self.angle is None else np.degrees(self.angle)

    def on_time_grid(self, dt: float) -> Result:
        """The results interpolated on a uniform time grid of spacing dt [s]."""
        t = np.arange(self.time[0], self.time[-1] + 0.5 * dt, dt)
        return self._resample(self.time, t, "time")

    def on_angle_grid(self, dtheta: float) -> Result:
        """The results interpolated on a uniform crank-angle grid of spacing dtheta [rad]."""
        if self.angle is None:
            raise ValueError("these results have no crank angle (set experiment.crank)")
        a = np.arange(self.angle[0], self.angle[-1] + 0.5 * dtheta, dtheta)
        return self._resample(self.angle, a, "angle")

    def _resample(self, base: np.ndarray, new: np.ndarray, kind: str) -> Result:
        keep = np.concatenate([[True], np.diff(base) > 0])
        b = base[keep]
        sig = {k: np.interp(new, b, v[keep]) for k, v in self.signals.items()}
        t = new if kind == "time" else np.interp(new, b, self.time[keep])
        ang = new if kind == "angle" else (None if self.angle is None else
                                           np.interp(new, b, self.angle[keep]))
        return Result(t, sig, dict(self.units), ang, dict(self.descriptions),
                      dict(self.summary), self.failed, set(self.internal))

    def __post_init__(self) -> None:
        # units as engineers write them (N*m, kg*m^2), the same in the store and files
        self.units = {n: U.pretty(u) for n, u in self.units.items()}

    # -- other views ----------------------------------------------------------------
    def to_xarray(self) -> Any:
        """An xarray Dataset: a variable per signal with `units` and `long_name`; for
        engine runs the dimensions (cycle, crank_angle), else (time). The layout of the
        run's results.nc (`cdasys.solver.store`)."""
        from .store import to_xarray
        return to_xarray(self)

    def to_pandas(self, names: list[str] | None = None) -> Any:
        """A pandas DataFrame, a row per sample, a column per signal (SI values), indexed
        by time [s]; `crank angle [deg]` first when there is one. Units in `df.attrs`."""
        import pandas as pd
        names = list(names or self.names())
        cols: dict[str, np.ndarray] = {}
        units: dict[str, str] = {}
        if self.angle is not None:
            cols["crank angle"] = np.degrees(self.angle)
            units["crank angle"] = "deg"
        for n in names:
            cols[n] = self.signals[n]
            units[n] = self.unit(n)
        df = pd.DataFrame(cols, index=pd.Index(self.time, name="time"))
        df.attrs["units"] = {"time": "s", **units}
        return df

    # -- writing --------------------------------------------------------------------
    def write_store(self, path: Path) -> Path:
        """The run's results store (netCDF4/HDF5, compressed, lossless)."""
        from .store import write_store
        return write_store(self, path)

    def write_csv(self, path: Path, names: list[str] | None = None) -> Path:
        """CSV, a column per signal with its unit in the header ("J1.w [rad/s]"), values
        written by pandas at full precision (shortest round-trip form)."""
        from .store import atomic_path
        df = self.to_pandas(names)
        u = df.attrs["units"]
        df.columns = [f"{c} [{u[c]}]" for c in df.columns]
        df.index.name = "time [s]"
        with atomic_path(Path(path)) as tmp:
            df.to_csv(tmp)
        return Path(path)

    def write_mat(self, path: Path, names: list[str] | None = None) -> Path:
        """The .mat of Modelica tools (dsres, MATLAB v4): DyMat and the tools' readers
        open it (`cdasys.solver.matfile`)."""
        from .matfile import write_dsres
        return write_dsres(self, path, names)

    def write_summary(self, path: Path) -> None:
        from .store import atomic_path
        doc = {k: v for k, v in self.summary.items() if k != "report_text"}
        if self.failed:
            doc.setdefault("reason", self.failed)
        with atomic_path(Path(path)) as tmp:
            with open(tmp, "w") as fh:
                json.dump(_jsonable(doc), fh, indent=2)
                fh.write("\n")

    def save(self, folder: str | Path, names: list[str] | None = None, csv: bool = False,
             mat: bool = False) -> Path:
        """results.nc and summary.json into `folder` (and the CSV, .mat if asked)."""
        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        self.write_store(out / "results.nc")
        if csv:
            self.write_csv(out / "timeseries.csv", names)
        if mat:
            self.write_mat(out / "timeseries.mat", names)
        self.write_summary(out / "summary.json")
        return out


def mat_name(name: str) -> str:
    """A MATLAB-safe field name for a signal name (dots and brackets -> underscores)."""
    s = re.sub(r"[^0-9A-Za-z_]", "_", name)
    s = re.sub(r"_+", "_", s).strip("_")
    if not s or not s[0].isalpha():
        s = "v_" + s
    return s[:63]


def quantity(value: float, unit: str) -> dict[str, Any]:
    """A figure of summary.json: value in `unit` (converted from SI), with its unit."""
    v = float(U.from_si(value, unit))
    return {"value": v if math.isfinite(v) else None, "unit": unit}


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_jsonable(v) for v in x.tolist()]
    if isinstance(x, (np.floating, float)):
        f = float(x)
        return f if math.isfinite(f) else None
    if isinstance(x, np.integer):
        return int(x)
    return x
