"""The paper's engine in four-cylinder mode (models/normal.yaml) at two more operating
points, 3000 rpm / 2 bar and 2000 rpm / 6 bar BMEP, against the plausibility bands of a
real 1.6 L GDI engine there (the 1000 rpm / 2 bar point: tests/test_engine_model.py).

Sources of the bands (read before the runs). The bands were set by an independent
review (a reviewer who did not see the model's results, issue 15), mostly from
engineering knowledge of this class of engine; where its sources were retrieved they
are quoted:
- BSFC (gasoline; the model burns iso-octane, LHV 44.3 MJ/kg against 42.5-43.5 for
  gasoline, so its BSFC should come out 2-4 % lower): 360-470 g/kWh at 3000/2, 245-300
  at 2000/6: BSFC maps of naturally aspirated and GDI engines (Heywood 1988 Ch. 15; EPA
  ALPHA benchmark maps); "250-350 g/kWh for naturally aspirated Otto cycle gasoline
  passenger cars" (en.wikipedia.org/wiki/Consumption_map).
- MAP 0.36-0.55 bar at 3000/2, 0.58-0.78 at 2000/6: gross IMEP from the charge energy
  (a naturally aspirated engine gives about 11-12 bar of gross IMEP per bar of MAP).
- exhaust manifold gas 850-1050 K at 3000/2, 830-1020 K at 2000/6: Heywood 1988 Ch.
  14-15 (exhaust temperature rising with speed and load).
- peak mean gas temperature 2150-2550 K at 3000/2, 2350-2750 K at 2000/6 (Heywood 1988
  Ch. 9).
- gross indicated efficiency 33-39 % at 3000/2, 36-42 % at 2000/6: 0.78-0.88 of the
  fuel-air Otto cycle at CR 12 (45-48 %; Heywood 1988 Ch. 5, 9).
- wall heat 18-32 % of the fuel energy at 3000/2, 15-26 % at 2000/6: Heywood 1988 Ch. 12
  (a smaller share at higher speed and load).
- FMEP (mechanical and accessories, no pumping) 0.75-1.25 bar at 3000/2, 0.65-1.05 at
  2000/6: Patton, Nitschke and Heywood, SAE 890836, with the ~25 % friction reduction of
  recent engines (Sandoval and Heywood, SAE 2003-01-0725).
- 10-90 % burn 20-36 deg at 3000/2, 15-28 deg at 2000/6, 50-90 % longer than 10-50 %:
  Heywood 1988 Ch. 9; Hires, Tabaczynski and Novak, SAE 780232 (burn angles grow with
  speed about as N^(1/3); the residual falls with speed and load).
- MFB50 at the MBT spark 6-11 deg ATDC at 3000/2, 6-10 at 2000/6 (Heywood 1988 Ch. 9;
  ~10 deg), and the MBT spark 28-45 deg BTDC at 3000/2, 14-28 at 2000/6 (MFB50 less the
  0-50 % burn).
The tests the engine misses today are strict xfails with the measured values: each
band is its own test, so a change that brings one into its band shows.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest

import cdasys

MODELS = Path(__file__).resolve().parent.parent / "models"

POINTS = {"3000rpm_2bar": ("3000 rpm", "2 bar"), "2000rpm_6bar": ("2000 rpm", "6 bar")}

#: (point, quantity) -> (low, high); engine quantities, or per firing cylinder
BANDS = {
    ("3000rpm_2bar", "BSFC"): (360.0, 470.0),
    ("3000rpm_2bar", "MAP"): (0.36, 0.55),
    ("3000rpm_2bar", "exhaust_temperature"): (850.0, 1050.0),
    ("3000rpm_2bar", "T_max"): (2150.0, 2550.0),
    ("3000rpm_2bar", "eta_gross"): (0.33, 0.39),
    ("3000rpm_2bar", "wall_heat_fraction"): (0.18, 0.32),
    ("3000rpm_2bar", "FMEP"): (0.75, 1.25),
    ("3000rpm_2bar", "burn_10_90"): (20.0, 36.0),
    ("3000rpm_2bar", "MFB50"): (6.0, 11.0),
    ("3000rpm_2bar", "spark"): (28.0, 45.0),
    ("2000rpm_6bar", "BSFC"): (245.0, 300.0),
    ("2000rpm_6bar", "MAP"): (0.58, 0.78),
    ("2000rpm_6bar", "exhaust_temperature"): (830.0, 1020.0),
    ("2000rpm_6bar", "T_max"): (2350.0, 2750.0),
    ("2000rpm_6bar", "eta_gross"): (0.36, 0.42),
    ("2000rpm_6bar", "wall_heat_fraction"): (0.15, 0.26),
    ("2000rpm_6bar", "FMEP"): (0.65, 1.05),
    ("2000rpm_6bar", "burn_10_90"): (15.0, 28.0),
    ("2000rpm_6bar", "MFB50"): (6.0, 10.0),
    ("2000rpm_6bar", "spark"): (14.0, 28.0),
}

#: the bands the engine misses today (2026-12-25, combustion efficiency 0.95, the
#: lumped exhaust walls, the published valve curve, the Chen-Flynn fit to Sandoval and
#: Heywood's friction), with what it gives there
MISSES = {
    ("3000rpm_2bar", "burn_10_90"): "37.6-38.0 deg",
    ("3000rpm_2bar", "spark"): "MBT at 50.5 deg",
    ("2000rpm_6bar", "burn_10_90"): "30.2 deg",
    ("2000rpm_6bar", "spark"): "MBT at 37.5 deg",
}

#: per firing cylinder (the rest are engine quantities)
PER_CYLINDER = {"T_max", "eta_gross", "wall_heat_fraction", "burn_10_90", "MFB50"}


def _run(point: str, spark_shift: float = 0.0) -> dict:
    speed, bmep = POINTS[point]
    ov = {"speed": speed, "bmep": bmep, "experiment.cycles": 60}
    if spark_shift:
        ov["ecu.spark_table"] = f"{[spark_of(point) + spark_shift] * 12} deg"
    return cdasys.load(MODELS / "normal.yaml", ov).simulate(progress=False).summary


@cache
def spark_of(point: str) -> float:
    """The spark advance the ECU's table gives at the point [deg BTDC]."""
    import numpy as np
    m = cdasys.load(MODELS / "normal.yaml", {"experiment.cycles": 1})
    ecu = m.components["ecu"].param
    speeds = np.asarray(ecu["op_speeds"]) * 60 / (2 * np.pi)
    bmeps = np.asarray(ecu["op_bmeps"]) / 1e5
    table = np.degrees(np.asarray(ecu["spark_table"])).reshape(len(speeds), len(bmeps))
    speed, bmep = (float(x.split()[0]) for x in POINTS[point])
    return float(table[list(speeds.round()).index(speed), list(bmeps.round(3)).index(bmep)])


@pytest.fixture(scope="module")
def point_runs():
    """Each point's run at the table's spark, the ECU holding the BMEP target."""
    return {p: _run(p) for p in POINTS}


@pytest.mark.parametrize("point", POINTS)
def test_converges_to_the_target(point_runs, point):
    e = point_runs[point]["engine"]
    assert e["converged"] is True
    assert abs(e["BMEP"]["value"] - float(POINTS[point][1].split()[0])) < 0.02
    assert e["lambda"]["value"] == pytest.approx(1.0, abs=0.02)


def _band_cases():
    for key, (lo, hi) in BANDS.items():
        marks = ()
        if key in MISSES:
            marks = pytest.mark.xfail(strict=True, reason=f"{key[1]}: {MISSES[key]}; issue 15")
        yield pytest.param(key[0], key[1], lo, hi, marks=marks, id=f"{key[0]}-{key[1]}")


@pytest.mark.parametrize("point, quantity, lo, hi", list(_band_cases()))
def test_in_the_range_of_a_real_engine(point_runs, point, quantity, lo, hi):
    """One band at one point; "spark" is the table's spark there, which
    test_the_table_holds_the_mbt_spark shows to be the model's MBT spark."""
    s = point_runs[point]
    if quantity == "spark":
        values = [spark_of(point)]
    elif quantity == "MAP":
        values = [v["value"] for v in s["engine"]["MAP"].values()]
    elif quantity in PER_CYLINDER:
        values = [c[quantity]["value"] for c in s["cylinders"].values()]
    else:
        values = [s["engine"][quantity]["value"]]
    assert all(lo <= v <= hi for v in values), values


@pytest.mark.parametrize("point", POINTS)
def test_the_friction_is_the_published_model_s(point_runs, point, published_fmep):
    """The engine's Chen-Flynn FMEP (fitted once to Sandoval and Heywood's model, SAE
    2003-01-0725, over its map) is within 0.05 bar of that model at the run's own speed
    and manifold pressure."""
    e = point_runs[point]["engine"]
    assert e["FMEP"]["value"] == pytest.approx(published_fmep(e), abs=0.05)


@pytest.mark.parametrize("point", POINTS)
def test_the_slow_end_of_the_burn(point_runs, point):
    """50-90 % burns longer than 10-50 % (Heywood 1988 Ch. 9: the end of the burn at
    the walls), in each cylinder."""
    for name, c in point_runs[point]["cylinders"].items():
        assert c["burn_50_90"]["value"] > c["burn_10_50"]["value"], name


@pytest.mark.parametrize("point", POINTS)
def test_the_table_holds_the_mbt_spark(point_runs, point):
    """+-4 deg around the table's spark give a lower gross indicated efficiency at the
    same BMEP: the table holds the MBT spark of this model at the point."""
    def eta(s):
        v = [c["eta_gross"]["value"] for c in s["cylinders"].values()]
        return sum(v) / len(v)
    at = eta(point_runs[point])
    for shift in (-4.0, 4.0):
        assert at > eta(_run(point, shift)), shift
