"""The results store: one self-describing, compressed netCDF4/HDF5 file per run.

Written and read through xarray with the h5netcdf engine, so that any netCDF4 reader
(xarray, netCDF4-python, ncdump, MATLAB's ncread, Panoply) opens it. Values are the
float64 values of the Result (SI units, lossless), each variable with `units` and
`long_name` attributes; zlib (deflate) compression with the byte shuffle filter.

Two layouts:

- time runs: one dimension `time`, the coordinate `time` [s] (and `crank_angle` [rad]
  when the model has a crank);
- engine runs (crank domain, samples on a uniform crank-angle grid): dimensions
  `cycle` (1, 2, ...) and `crank_angle` (0 ... 720 deg within the cycle, both ends, so
  that a cycle is closed: the end of cycle k is the start of cycle k+1, stored in both
  rows). `time` and the absolute crank angle `angle` [rad] are 2D coordinates. A
  cycle not completed (a failed or interrupted run) is padded with NaN after its last
  sample; `open_result` drops the padding.

`open_result(path)` gives back the Result (flat samples, the summary included).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cdasys.components import units as U

if TYPE_CHECKING:
    import xarray as xr

    from .results import Result

CYCLE = 4 * math.pi          # one engine cycle: 720 deg
FORMAT = "cdasys-results-1"
ENCODING = {"zlib": True, "complevel": 1, "shuffle": True}  # deflate level 1: most of
# the gain of level 6 (measured on the engine: 0.5 % larger) at a third of the time


def cycle_grid(res: Result) -> tuple[int, int] | None:
    """(points per cycle K, number of cycles) when the run's samples lie on a uniform
    crank-angle grid whose step divides 720 deg; else None (the time layout)."""
    a = res.angle
    if a is None or len(a) < 2:
        return None
    h = float(a[1] - a[0])
    if h <= 0:
        return None
    k = CYCLE / h
    if abs(k - round(k)) > 1e-6 or round(k) < 2:
        return None
    steps = np.diff(a)
    if not np.allclose(steps, h, rtol=1e-6, atol=1e-9 * CYCLE):
        return None
    K = int(round(k))
    n = len(a)
    return K, max(1, math.ceil((n - 1) / K))


def _to_2d(v: np.ndarray, K: int, ncyc: int) -> np.ndarray:
    g = np.arange(ncyc)[:, None] * K + np.arange(K + 1)[None, :]
    out = np.full(g.shape, np.nan)
    ok = g < len(v)
    out[ok] = v[g[ok]]
    return out


def _attrs(res: Result, name: str) -> dict[str, str]:
    return {"units": U.pretty(res.unit(name)), "long_name": res.descriptions.get(name, "")}


Layout = tuple[dict[str, int], dict[str, tuple[tuple[str, ...], np.ndarray, dict[str, str]]],
               tuple[str, ...], dict[str, Any]]


def _layout(res: Result) -> Layout:
    """(dimensions, coordinates, the data variables' dimensions, global attributes)."""
    grid = cycle_grid(res)
    attrs = _global_attrs(res, grid)
    if grid is None:
        coords: dict[str, Any] = {"time": (("time",), res.time, {"units": "s",
                                                                  "long_name": "time"})}
        if res.angle is not None:
            coords["crank_angle"] = (("time",), res.angle, {
                "units": "rad", "long_name": "crank angle since the start of the run"})
        return {"time": len(res.time)}, coords, ("time",), attrs
    K, ncyc = grid
    h_deg = math.degrees(float(res.angle[1] - res.angle[0]))  # type: ignore[index]
    dims = ("cycle", "crank_angle")
    coords = {
        "cycle": (("cycle",), np.arange(1, ncyc + 1), {
            "long_name": "engine cycle (1: the first simulated)"}),
        "crank_angle": (("crank_angle",), np.arange(K + 1) * h_deg, {
            "units": "deg", "long_name": "crank angle in the cycle, from the cycle's start "
                                         "(0 deg: the crank angle at the start of the run)"}),
        "time": (dims, _to_2d(res.time, K, ncyc), {"units": "s", "long_name": "time"}),
        "angle": (dims, _to_2d(res.angle, K, ncyc), {  # type: ignore[arg-type]
            "units": "rad", "long_name": "crank angle since the start of the run"}),
    }
    return {"cycle": ncyc, "crank_angle": K + 1}, coords, dims, attrs


def _values(res: Result, name: str, sizes: dict[str, int]) -> np.ndarray:
    v = np.asarray(res.signals[name], dtype=float)
    if "cycle" in sizes:
        return _to_2d(v, sizes["crank_angle"] - 1, sizes["cycle"])
    return v


def to_xarray(res: Result) -> xr.Dataset:
    """The Result as an xarray Dataset (the layout of the store, see the module doc)."""
    import xarray as xr
    sizes, coords, dims, attrs = _layout(res)
    data = {n: (dims, _values(res, n, sizes), _attrs(res, n)) for n in res.names()}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _global_attrs(res: Result, grid: tuple[int, int] | None) -> dict[str, Any]:
    from cdasys import __version__
    prov = res.summary.get("provenance") or {}
    attrs: dict[str, Any] = {
        "title": f"cdasys results of {res.summary.get('model', 'a model')}",
        "format": FORMAT,
        "layout": "cycle x crank_angle" if grid else "time",
        "status": res.summary.get("status", "failed" if res.failed else "completed"),
        "cdasys_version": str(prov.get("cdasys version", __version__)),
        "source": "cdasys (acausal component models compiled to CasADi)",
    }
    if res.failed:
        attrs["reason"] = str(res.failed)
    if prov:
        attrs["command_line"] = str(prov.get("command line", ""))
        attrs["model_hash"] = str(prov.get("model hash", ""))
        attrs["provenance"] = json.dumps(_plain(prov))
    attrs["summary"] = json.dumps(_plain({k: v for k, v in res.summary.items()
                                          if k != "report_text"}))
    return attrs


def _plain(x: Any) -> Any:
    from .results import _jsonable
    return _jsonable(x)


def from_xarray(ds: xr.Dataset) -> Result:
    """A Result from a Dataset in the store's layout (the inverse of `to_xarray`)."""
    var_attrs = {str(n): dict(ds[n].attrs) for n in ds.data_vars}
    return _result(lambda n: np.asarray(ds[n].values), var_attrs, dict(ds.attrs),
                   "cycle" in ds.dims, "crank_angle" in ds.coords)


def _result(get: Any, var_attrs: dict[str, dict[str, Any]], attrs: dict[str, Any],
            cycles: bool, has_angle: bool) -> Result:
    from .results import Result
    names = list(var_attrs)
    units = {n: str(var_attrs[n].get("units", "1")) for n in names}
    desc = {n: str(var_attrs[n].get("long_name", "")) for n in names}
    summary = json.loads(attrs.get("summary", "{}"))
    failed = attrs.get("reason") if attrs.get("status") in ("failed", "interrupted") \
        else None
    if cycles:
        tt = get("time")
        K = tt.shape[1] - 1
        g = np.arange(tt.shape[0])[:, None] * K + np.arange(K + 1)[None, :]
        ok = np.isfinite(tt)
        n = int(g[ok].max()) + 1

        def flat(a: np.ndarray) -> np.ndarray:
            out = np.empty(n)
            out[g[ok]] = a[ok]
            return out
        time = flat(tt)
        angle: np.ndarray | None = flat(get("angle"))
        signals = {k: flat(get(k)) for k in names}
    else:
        time = get("time")
        angle = get("crank_angle") if has_angle else None
        signals = {k: get(k) for k in names}
    return Result(time=time, signals=signals, units=units, angle=angle, descriptions=desc,
                  summary=summary, failed=failed)


def write_store(res: Result, path: str | Path) -> Path:
    """Write the store to `path`, through a temporary name in the same folder renamed
    at the end: an interrupted write leaves no truncated file. (Written with h5netcdf
    directly: the same file as xarray's to_netcdf, without its per-variable overhead.)"""
    import h5netcdf
    path = Path(path)
    sizes, coords, dims, attrs = _layout(res)
    comp = {"compression": "gzip", "compression_opts": ENCODING["complevel"],
            "shuffle": True}
    coord_names = " ".join(c for c, (d, _, _) in coords.items() if d == dims and
                           c not in dims)
    with atomic_path(path) as tmp, h5netcdf.File(tmp, "w") as f:
        f.dimensions = dict(sizes)
        f.attrs.update(attrs)
        for c, (d, v, a) in coords.items():
            var = f.create_variable(c, d, data=v, **(comp if len(d) > 1 else {}))
            var.attrs.update(a)
        for n in res.names():
            v = _values(res, n, sizes)
            # one chunk per variable (< 1 MB for 80 cycles): better compression, less
            # bookkeeping than many small chunks
            chunks = v.shape if v.nbytes <= 8 << 20 else True
            var = f.create_variable(n, dims, data=v, chunks=chunks, **comp)
            var.attrs.update(_attrs(res, n))
            if coord_names:
                var.attrs["coordinates"] = coord_names
    return path


def open_result(path: str | Path) -> Result:
    """Open a run's results store (`results.nc` of a run folder, or the folder) as a
    Result: the same signals, units, descriptions and summary as the run had."""
    import h5netcdf
    p = Path(path)
    if p.is_dir():
        p = p / "results.nc"
    if not p.exists():
        raise FileNotFoundError(f"no results store {p}")
    with h5netcdf.File(p, "r") as f:
        coords = {"time", "angle", "crank_angle", "cycle"}
        var_attrs = {n: dict(v.attrs) for n, v in f.variables.items() if n not in coords}
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{p} is not a cdasys results store (format "
                             f"{f.attrs.get('format')!r})")
        return _result(lambda n: np.asarray(f.variables[n][...], dtype=float), var_attrs,
                       dict(f.attrs), "cycle" in f.dimensions,
                       "crank_angle" in f.variables and "cycle" not in f.dimensions)


class atomic_path:
    """`with atomic_path(final) as tmp:` write to tmp; renamed to final on success,
    removed on any failure or interrupt."""

    def __init__(self, final: Path):
        self.final = Path(final)
        self.tmp = self.final.with_name(f".{self.final.name}.{os.getpid()}.tmp")

    def __enter__(self) -> Path:
        return self.tmp

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            os.replace(self.tmp, self.final)
        else:
            try:
                self.tmp.unlink()
            except FileNotFoundError:
                pass
