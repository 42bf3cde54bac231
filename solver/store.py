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
        "cdasys_version": str(prov.get("cdasys_version", __version__)),
        "source": "cdasys (acausal component models compiled to CasADi)",
    }
    if res.failed:
        attrs["reason"] = str(res.failed)
    if prov:
        attrs["command_line"] = str(prov.get("command_line", ""))
        attrs["model_hash"] = str(prov.get("model_hash", ""))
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
    at the end: an interrupted write leaves no truncated file.

    Written with h5py in the netCDF4 layout that h5netcdf (and the netCDF C library)
    write: dimension scales with `_Netcdf4Dimid`, `_Netcdf4Coordinates`,
    `_NCProperties`, creation order tracked; each variable gzip (deflate) compressed
    with the byte shuffle filter, so that every netCDF4/HDF5 reader decodes it. The
    chunks are shuffled and deflated here, on threads (`isal`, the ISA-L deflate, when
    installed: about 8x faster than zlib at a 1.5 % larger file; else zlib), and written
    as they are with `write_direct_chunk`; tests/test_results.py checks the file
    against the one xarray writes through h5netcdf."""
    import h5py
    path = Path(path)
    sizes, coords, dims, attrs = _layout(res)
    dim_ids = {d: i for i, d in enumerate(sizes)}
    aux = " ".join(c for c, (d, _, _) in coords.items() if d == dims and c not in dims)
    # (name, values, dimensions, attributes, compressed): coordinates first
    items: list[tuple[str, np.ndarray, tuple[str, ...], dict[str, str], bool]] = [
        (c, np.asarray(v), tuple(d), a, len(d) > 1) for c, (d, v, a) in coords.items()]
    for n in res.names():
        a = _attrs(res, n)
        if aux:
            a["coordinates"] = aux
        items.append((n, _values(res, n, sizes), dims, a, True))
    with atomic_path(path) as tmp, h5py.File(tmp, "w", track_order=True) as f:
        f.attrs.update(attrs)
        for name, v, d, _a, _ in items:       # the dimension scales
            if d == (name,):
                ds = f.create_dataset(name, data=v, track_order=True)
                ds.attrs["_Netcdf4Dimid"] = np.array(dim_ids[name], dtype=np.int32)
                ds.make_scale(name)
        low = _LowLevel(f)
        scales = {d: f[d].id for d in sizes}
        for (name, v, d, a, _), chunks in zip(items, _encoded(items)):
            if d == (name,):
                dsid = scales[name]
            else:
                dsid = low.dataset(name, v, chunks)
                for k, dim in enumerate(d):
                    h5py.h5ds.attach_scale(dsid, scales[dim], k)
            low.attr(dsid, "_Netcdf4Coordinates",
                     np.array([dim_ids[x] for x in d], dtype=np.int32))
            for k, text in a.items():
                low.attr(dsid, k, text)
        from cdasys import __version__
        props = (f"version=2,cdasys={__version__},hdf5={h5py.version.hdf5_version},"
                 f"h5py={h5py.__version__}")
        f.attrs["_NCProperties"] = np.array(
            props, dtype=h5py.string_dtype(encoding="ascii", length=len(props)))
    return path


CHUNK_BYTES = 4 << 20     # at most 4 MiB a chunk (a run of 80 cycles: one chunk a signal)


def _chunk_shape(shape: tuple[int, ...]) -> tuple[int, ...]:
    """Whole rows (cycles) per chunk, as many as fit in CHUNK_BYTES."""
    row = int(np.prod(shape[1:], dtype=np.int64)) * 8 if len(shape) > 1 else 8
    rows = max(1, min(shape[0], CHUNK_BYTES // max(row, 1)))
    return (rows, *shape[1:])


def _deflate() -> Any:
    try:
        from isal import isal_zlib
        return lambda b: isal_zlib.compress(b, 2)
    except ImportError:
        import zlib
        return lambda b: zlib.compress(b, ENCODING["complevel"])


def _encode(v: np.ndarray, deflate: Any) -> list[tuple[tuple[int, ...], bytes]]:
    """The chunks of `v` as HDF5's shuffle and deflate filters write them: (offset,
    bytes); the last chunk padded to the full chunk shape."""
    cs = _chunk_shape(v.shape)
    out = []
    for r0 in range(0, v.shape[0], cs[0]):
        part = v[r0:r0 + cs[0]]
        if part.shape[0] < cs[0]:
            pad = np.zeros(cs, dtype=v.dtype)
            pad[:part.shape[0]] = part
            part = pad
        b = np.ascontiguousarray(part).view(np.uint8).reshape(-1, v.dtype.itemsize)
        out.append(((r0,) + (0,) * (v.ndim - 1), deflate(b.T.tobytes())))
    return out


def _encoded(items: list[Any]) -> Any:
    """The encoded chunks of each item (None for the uncompressed ones), in order,
    computed on threads (zlib and ISA-L release the GIL while they deflate)."""
    from concurrent.futures import ThreadPoolExecutor
    deflate = _deflate()
    from .cores import available_cores
    n = min(available_cores(), 4)
    with ThreadPoolExecutor(max(n, 1)) as pool:
        futs = [pool.submit(_encode, np.asarray(v, dtype=float), deflate) if packed
                and np.asarray(v).size else None for _, v, _, _, packed in items]
        for fu in futs:
            yield None if fu is None else fu.result()


class _LowLevel:
    """Datasets and attributes through h5py's low-level API (what h5py's high-level
    create_dataset and attrs do, without their per-call overhead: a third of the store's
    time for 200 signals). The same file: variable-length UTF-8 string attributes,
    attribute creation order tracked, gzip + shuffle, fill value 0."""

    def __init__(self, f: Any):
        import h5py
        self.h5 = h5py
        self.f = f
        self.lcpl = h5py.h5p.create(h5py.h5p.LINK_CREATE)
        self.lcpl.set_char_encoding(h5py.h5t.CSET_UTF8)
        self.str_type = h5py.h5t.py_create(h5py.string_dtype("utf-8"), logical=True)
        self.str_dtype = h5py.string_dtype("utf-8")
        self.scalar = h5py.h5s.create(h5py.h5s.SCALAR)
        self.dcpl: dict[tuple[tuple[int, ...], bool], Any] = {}

    def _dcpl(self, shape: tuple[int, ...], packed: bool) -> Any:
        h5p = self.h5.h5p
        key = (shape, packed)
        if key not in self.dcpl:
            p = h5p.create(h5p.DATASET_CREATE)
            p.set_attr_creation_order(h5p.CRT_ORDER_TRACKED | h5p.CRT_ORDER_INDEXED)
            if packed:
                p.set_chunk(_chunk_shape(shape))
                p.set_shuffle()
                p.set_deflate(ENCODING["complevel"])
                p.set_fill_value(np.array(0.0))
            self.dcpl[key] = p
        return self.dcpl[key]

    def dataset(self, name: str, v: np.ndarray, chunks: Any) -> Any:
        h5 = self.h5
        v = np.asarray(v)
        space = h5.h5s.create_simple(v.shape, v.shape)
        tid = h5.h5t.py_create(v.dtype.newbyteorder("<") if v.dtype.kind == "f" else
                               v.dtype)
        dsid = h5.h5d.create(self.f.id, name.encode("utf-8"), tid, space,
                             dcpl=self._dcpl(v.shape, chunks is not None), lcpl=self.lcpl)
        if chunks is None:
            if v.size:
                dsid.write(h5.h5s.ALL, h5.h5s.ALL, np.ascontiguousarray(v))
        else:
            for off, data in chunks:
                dsid.write_direct_chunk(off, data)
        return dsid

    def attr(self, dsid: Any, name: str, value: Any) -> None:
        h5 = self.h5
        if isinstance(value, str):
            aid = h5.h5a.create(dsid, name.encode("utf-8"), self.str_type, self.scalar)
            aid.write(np.array(value, dtype=self.str_dtype))
        else:
            value = np.asarray(value)
            aid = h5.h5a.create(dsid, name.encode("utf-8"), h5.h5t.py_create(value.dtype),
                                h5.h5s.create_simple(value.shape))
            aid.write(np.ascontiguousarray(value))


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
