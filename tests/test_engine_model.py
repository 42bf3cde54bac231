"""The paper's engine in four-cylinder mode (models/normal.yaml) at 1000 rpm, 2 bar BMEP:
a periodic cycle, the target BMEP, and results in the range of a real 1.6 L SI engine."""

from __future__ import annotations

import pytest

import cdasys


def test_converges_to_the_target(normal_run):
    s, _ = normal_run
    e = s["engine"]
    assert e["converged"] is True and e["IMEP_change"]["value"] < 1e-3
    assert abs(e["BMEP"]["value"] - 2.0) < 0.02
    assert e["speed"]["value"] == pytest.approx(1000.0, rel=1e-3)


def test_in_the_range_of_a_real_engine(normal_run):
    s, out = normal_run
    e = s["engine"]
    for k in ("manifold1.p", "manifold2.p"):
        assert 0.3 <= e["MAP"][k]["value"] <= 0.6, (k, e["MAP"][k])
    assert 280 <= e["BSFC"]["value"] <= 450
    assert e["lambda"]["value"] == pytest.approx(1.0, abs=0.02)
    for name, c in s["cylinders"].items():
        assert 10 <= c["PcylMax"]["value"] <= 30, (name, c["PcylMax"])
        assert 5 <= c["MFB50"]["value"] <= 12, (name, c["MFB50"])
        assert c["PMEP"]["value"] < 0          # throttled: a pumping loss
    for f in ("pressure_theta.png", "pressure_volume.png", "torque_speed.png",
              "cylinders.csv"):
        assert (out / f).exists()


def test_spark_in_the_model_is_near_mbt(models):
    """Around the table's spark, +-4 deg give less work from the same air and fuel: the
    table holds the MBT spark of this model (within the spread of a sweep)."""
    base = {"experiment.cycles": 12, "ecu.Ki": "0 rad/Pa", "ecu.Kp": "0 rad/Pa",
            "ecu.stop_when_converged": False, "ecu.throttle_start": "4.72 deg",
            "manifold1.p_start": "0.305 bar", "manifold2.p_start": "0.305 bar"}
    imep = {}
    for spark in (13.5, 17.5, 21.5):
        ov = dict(base, **{"ecu.spark_table": f"{[spark] * 12} deg"})
        r = cdasys.load(models / "normal.yaml", ov).simulate(progress=False)
        imep[spark] = sum(c["IMEP_net"]["value"] for c in r.summary["cylinders"].values())
    assert imep[17.5] > imep[13.5] and imep[17.5] > imep[21.5], imep
