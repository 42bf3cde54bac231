"""Measured in-cylinder pressure: the data-set format of the combustion calibration.

A data set is a folder::

    dataset.yaml        the engine, and per operating point its conditions and file
    <point>.csv         crank angle and the pressure of every recorded cycle

`dataset.yaml`::

    description: 1.6 L GDI, cylinder 2, 100 cycles per point
    engine: {bore: 72 mm, stroke: 97 mm, rod: 152.2 mm, cr: 12, T_wall: 450 K}
    cylinder: {C_wall: 1.3}   # optional: other Cylinder parameters of the model
    points:
      n1000_b2_4cyl:
        file: n1000_b2_4cyl.csv
        mode: 4                        # cylinders firing (4: normal, 2: CDA)
        speed: 1000 rpm
        bmep: 2 bar
        cylinder: 2
        spark_advance: 17.5 deg
        ivc: -150 deg                  # intake closing, local (0 = firing TDC)
        evo: 140 deg                   # exhaust opening
        trapped_mass: 137.9 mg         # gas in the cylinder at IVC
        fuel_mass: 7.73 mg             # fuel in it (direct injection before IVC)
        burned_gas_fraction: 0.101     # residual and EGR, mass fraction at IVC
    truth: {C_DE: 1.15, ...}           # only in generated data: the multipliers used
    # generated data also says whether each point's engine run had reached its periodic
    # state (engine_converged: true/false, see `engine_cycles` of a synth spec)

The CSV: a header `crank_angle [deg],cycle_1 [bar],cycle_2 [bar],...` and one row per
crank angle, local (0 = firing TDC), one full cycle (720 deg) on a uniform grid.

The trapped mass, its fuel and its burned-gas fraction are what a three-pressure analysis
(or the air-path model) gives at a test bench; the calibration takes the pressure at IVC
from the traces themselves.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components import units as U
from cdasys.components.engine.analysis import Geometry

from ..yamlio import LDict, NetlistError, load_yaml
from .closed_cycle import MULTIPLIERS, ClosedCycleSpec

ENGINE_KEYS = {"bore": "m", "stroke": "m", "rod": "m", "cr": "1", "T_wall": "K"}
POINT_KEYS = {"speed": "rad/s", "bmep": "Pa", "spark_advance": "rad", "ivc": "rad",
              "evo": "rad", "trapped_mass": "kg", "fuel_mass": "kg",
              "burned_gas_fraction": "1"}
OPTIONAL_POINT = {"bmep"}
_HEADER = re.compile(r"^\s*([A-Za-z_][\w]*)\s*\[(.+)\]\s*$")


@dataclass
class PressurePoint:
    """One operating point: its conditions (SI) and its cycles (Pa) over theta (deg)."""

    name: str
    file: str
    mode: int
    cylinder: int
    values: dict[str, float]
    theta: np.ndarray
    cycles: np.ndarray          # (n_cycles, n_theta), Pa
    where: str = ""

    @property
    def mean(self) -> np.ndarray:
        """The ensemble average over the cycles (Pa)."""
        return self.cycles.mean(axis=0)

    def p_at(self, theta_deg: np.ndarray | float) -> np.ndarray:
        return np.interp(theta_deg, self.theta, self.mean, period=720.0)

    def p_ivc(self, half_window: float = 3.0) -> float:
        """Pressure at IVC from the mean trace: a straight line through +-3 deg around
        IVC (averages out the sensor noise)."""
        ivc = math.degrees(self.values["ivc"])
        sel = np.abs(((self.theta - ivc) + 360.0) % 720.0 - 360.0) <= half_window + 1e-9
        th = ((self.theta[sel] - ivc) + 360.0) % 720.0 - 360.0
        a, b = np.polyfit(th, self.mean[sel], 1)
        return float(b)

    def spec(self, geom: Geometry, T_wall: float, params: dict[str, float]
             ) -> ClosedCycleSpec:
        v = self.values
        m = v["trapped_mass"]
        return ClosedCycleSpec(
            name=self.name, bore=geom.bore, stroke=geom.stroke, rod=geom.rod, cr=geom.cr,
            speed=v["speed"], spark=v["spark_advance"], ivc=v["ivc"], evo=v["evo"],
            p_ivc=self.p_ivc(), trapped_mass=m, fuel_fraction=v["fuel_mass"] / m,
            burned_fraction=v["burned_gas_fraction"], T_wall=T_wall, params=dict(params))


@dataclass
class PressureData:
    path: Path
    description: str
    geometry: Geometry
    T_wall: float
    params: dict[str, float]
    points: list[PressurePoint]
    truth: dict[str, float] | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def specs(self) -> list[ClosedCycleSpec]:
        return [pt.spec(self.geometry, self.T_wall, self.params) for pt in self.points]


def si_value(raw: Any, unit: str, where: str, what: str) -> float:
    """A single value with a unit of `unit`'s dimension, in SI (errors at `where`)."""
    try:
        mag, u = U.parse_quantity(raw)
    except U.UnitError as exc:
        raise NetlistError(f"{what}: {exc}", where) from None
    if np.ndim(mag) != 0:
        raise NetlistError(f"{what}: a single value is expected", where)
    if not U.check_dimension(u, unit):
        raise NetlistError(f"{what}: expected a value in {U.pretty(unit)}, got "
                           f"'{raw}' ({U.pretty(u)})", where,
                           f"write e.g. '{raw} {unit}'" if u == "1" else None)
    return float(U.to_si(mag, u))


def read_cycles(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """A pressure CSV: (theta in deg, cycles in Pa with shape (n_cycles, n_theta))."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise NetlistError(f"cannot read the pressure file: {exc.strerror}",
                           str(path)) from None
    if len(rows) < 3:
        raise NetlistError("a pressure file needs a header and rows", f"{path}:1")
    units = []
    for j, h in enumerate(rows[0]):
        m = _HEADER.match(h)
        if not m:
            raise NetlistError(f"column {j + 1}: '{h}' is not 'name [unit]'", f"{path}:1",
                               "e.g. crank_angle [deg],cycle_1 [bar]")
        units.append(m.group(2))
    if not U.is_angle(units[0]):
        raise NetlistError(f"the first column is the crank angle, in deg (got "
                           f"'{units[0]}')", f"{path}:1")
    for u in units[1:]:
        if not U.check_dimension(u, "Pa"):
            raise NetlistError(f"a pressure column in '{u}'", f"{path}:1",
                               "write the pressure columns in bar or Pa")
    data = []
    for i, r in enumerate(rows[1:], start=2):
        if not r:
            continue
        if len(r) != len(units):
            raise NetlistError(f"{len(r)} values in a row of {len(units)} columns",
                               f"{path}:{i}")
        try:
            data.append([float(x) for x in r])
        except ValueError:
            raise NetlistError("a value that is not a number", f"{path}:{i}") from None
    a = np.array(data)
    theta = np.degrees(U.to_si(a[:, 0], units[0]))
    cyc = np.array([U.to_si(a[:, j], units[j]) for j in range(1, len(units))])
    if np.any(np.diff(theta) <= 0):
        raise NetlistError("the crank angle does not increase", str(path))
    if theta[-1] - theta[0] < 700.0:
        raise NetlistError(f"the file covers {theta[-1] - theta[0]:.0f} deg, not a cycle",
                           str(path), "write one full cycle, -360 to 360 deg")
    return theta, cyc


def write_cycles(path: Path, theta: np.ndarray, cycles: np.ndarray) -> None:
    """Write cycles (Pa) over theta (deg) as a pressure CSV in bar."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["crank_angle [deg]"] + [f"cycle_{i + 1} [bar]"
                                            for i in range(len(cycles))])
        for k, th in enumerate(theta):
            w.writerow([f"{th:.2f}"] + [f"{c[k] / 1e5:.5f}" for c in cycles])


def load_data(folder: str | Path) -> PressureData:
    """Read and check a data set folder (errors name the file and line)."""
    folder = Path(folder)
    f = folder / "dataset.yaml" if folder.is_dir() else folder
    folder = f.parent
    if not f.exists():
        raise NetlistError(f"no data set at {f}", None,
                           "a data set is a folder with dataset.yaml and the pressure CSVs")
    doc = load_yaml(f, str(f))
    if not isinstance(doc, LDict):
        raise NetlistError("dataset.yaml is a mapping with engine: and points:", f"{f}:1")
    eng = doc.get("engine")
    if not isinstance(eng, LDict):
        raise NetlistError("no engine: section (bore, stroke, rod, cr)", f"{f}:1")
    ev = {}
    for k, unit in ENGINE_KEYS.items():
        if k not in eng:
            if k == "T_wall":
                ev[k] = 450.0
                continue
            raise NetlistError(f"engine.{k} is missing", eng.where(),
                               f"add {k}: <value with unit>")
        ev[k] = si_value(eng[k], unit, eng.where(k), f"engine.{k}")
    geom = Geometry(ev["bore"], ev["stroke"], ev["rod"], ev["cr"])
    params: dict[str, float] = {}
    cyl = doc.get("cylinder") or {}
    if not isinstance(cyl, dict):
        raise NetlistError("cylinder: is a mapping of Cylinder parameters",
                           doc.where("cylinder"))
    from cdasys.components.engine.cylinder import Cylinder
    for k, raw in cyl.items():
        par = getattr(Cylinder, k, None)
        where = cyl.where(k) if isinstance(cyl, LDict) else str(f)
        if par is None or not hasattr(par, "unit") or k in MULTIPLIERS:
            raise NetlistError(f"cylinder.{k} is not a parameter of Cylinder that the "
                               "calibration may set", where)
        params[k] = si_value(raw, par.unit, where, f"cylinder.{k}")
    pts = doc.get("points")
    if not isinstance(pts, LDict) or not pts:
        raise NetlistError("no points: section", doc.where("points") if "points" in doc
                           else f"{f}:1", "points: {name: {file: ..., speed: ...}}")
    points = []
    for name, pd in pts.items():
        where = pts.where(name)
        if not isinstance(pd, LDict):
            raise NetlistError(f"point {name} is not a mapping", where)
        vals = {}
        for k, unit in POINT_KEYS.items():
            if k not in pd:
                if k in OPTIONAL_POINT:
                    vals[k] = math.nan
                    continue
                raise NetlistError(f"point {name}: {k} is missing", where)
            vals[k] = si_value(pd[k], unit, pd.where(k), f"point {name}: {k}")
        if not -2 * math.pi < vals["ivc"] < 0:
            raise NetlistError(f"point {name}: ivc must be local, between -720 and 0 deg "
                               "(0 = firing TDC)", pd.where("ivc"))
        file = pd.get("file")
        if not isinstance(file, str):
            raise NetlistError(f"point {name}: file: names its pressure CSV", where)
        theta, cyc = read_cycles(folder / file)
        points.append(PressurePoint(str(name), file, int(pd.get("mode", 4)),
                                    int(pd.get("cylinder", 1)), vals, theta, cyc, where))
    truth = doc.get("truth")
    return PressureData(f, str(doc.get("description") or ""), geom, ev["T_wall"], params,
                        points, {k: float(v) for k, v in truth.items()} if truth else None,
                        dict(doc.get("generated") or {}))
