"""Combustion calibration (issue 6): the closed-cycle model and its sensitivities, the
pressure data-set format, synthetic data with known multipliers, and their recovery by
`cdasys calibrate` (least squares against the paper's grid search), locally and on Dask."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from cdasys.systems.studies.closed_cycle import MULTIPLIERS, ClosedCycle, ClosedCycleSpec, ccv_nodes

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "tests" / "data" / "synth_quick.yaml"   # synth.yaml's points, 8 engine cycles
FULL_SPEC = ROOT / "models" / "calibration" / "synth.yaml"


def _spec(**kw) -> ClosedCycleSpec:
    """A closed cycle at 1000 rpm, 2 bar (the state at IVC of models/normal.yaml)."""
    base = dict(name="t", bore=0.072, stroke=0.097, rod=0.1522, cr=12.0,
                speed=1000 * math.pi / 30, spark=math.radians(17.5),
                ivc=math.radians(-150.0), evo=math.radians(140.0), p_ivc=0.345e5,
                trapped_mass=138.75e-6, fuel_fraction=0.0562, burned_fraction=0.098)
    base.update(kw)
    return ClosedCycleSpec(**base)


@pytest.fixture(scope="module")
def cc() -> ClosedCycle:
    return ClosedCycle(_spec())


def test_closed_cycle_compression_is_the_ideal_gas_at_ivc(cc):
    # at IVC the model starts from the given state: p, and T from p V = m R T
    assert cc.p_pre[0] == pytest.approx(0.345e5, rel=1e-9)
    sp = cc.spec
    from cdasys.components.engine import geometry as geo
    from cdasys.components.fluid.media import medium
    V = float(geo.volume(sp.ivc, sp.bore, sp.stroke, sp.rod, sp.cr))
    R = float(medium("engine_gas").R(np.array([sp.fuel_fraction, sp.burned_fraction])))
    assert sp.T_ivc() == pytest.approx(sp.p_ivc * V / (sp.trapped_mass * R), rel=1e-12)
    # the compression lies between the isothermal and the adiabatic (gamma 1.4) curves
    th = np.radians(np.degrees(cc.theta_pre))
    Vs = geo.volume(th, sp.bore, sp.stroke, sp.rod, sp.cr)
    k = len(Vs) - 1
    assert sp.p_ivc * (V / Vs[k]) < cc.p_pre[k] < sp.p_ivc * (V / Vs[k]) ** 1.4


def test_sensitivities_match_central_differences(cc):
    """CVODES forward sensitivities of the pressure trace against central differences
    (h = 1e-2: small enough for the truncation error of a smooth trace, large against
    the integrator's tolerance: rtol 1e-7 of 50 bar over 2 h is 25 Pa, against a
    sensitivity scale of 1e5 Pa for the weakest multiplier)."""
    C = np.array([1.15, 1.5, 0.85, 1.3])
    tr, J = cc.trace_and_jacobian(C)
    assert np.allclose(tr, cc.trace(C), rtol=1e-9, atol=1e-3)
    h = 1e-2
    for j, name in enumerate(MULTIPLIERS):
        e = np.zeros(4)
        e[j] = h
        fd = (cc.trace(C + e) - cc.trace(C - e)) / (2 * h)
        scale = np.max(np.abs(J[:, j]))
        assert scale > 1e3, f"{name}: the trace does not depend on it"
        assert np.max(np.abs(fd - J[:, j])) < 0.01 * scale, name


def test_other_cylinder_parameters_reach_the_model():
    """`cylinder:` of a data set (SI values) sets the closed cycle's Cylinder: a larger
    Woschni C2 and head area take more heat from the gas, a lower peak."""
    base = ClosedCycle(_spec()).trace(np.ones(4))
    cooler = ClosedCycle(_spec(params={"C2": 3.24e-3, "head_area_factor": 1.3}))
    assert cooler.sim.dae.p0[cooler.sim.dae.p.index("cyl.C2")] == pytest.approx(3.24e-3)
    assert cooler.trace(np.ones(4)).max() < base.max()


def test_multipliers_move_the_peak_as_expected(cc):
    base = cc.trace(np.ones(4))
    faster = cc.trace(np.array([1.0, 1.0, 1.2, 1.0]))     # C_TFS up: earlier, higher
    slower = cc.trace(np.array([1.0, 1.0, 1.0, 1.5]))     # C_TLS up: slower burn-up
    assert faster.max() > base.max() > slower.max()
    assert np.argmax(faster) <= np.argmax(base) <= np.argmax(slower)


def test_ccv_cubature_is_exact_for_quadratics():
    f, w = ccv_nodes(0.05)
    assert w.sum() == pytest.approx(1.0)
    x = np.log(f) / 0.05            # the standard normal nodes
    for j in (1, 2):
        assert np.sum(w * x[:, j]) == pytest.approx(0.0, abs=1e-15)
        assert np.sum(w * x[:, j] ** 2) == pytest.approx(1.0)
        assert np.sum(w * x[:, j] ** 3) == pytest.approx(0.0, abs=1e-12)
    assert np.sum(w * x[:, 1] * x[:, 2]) == pytest.approx(0.0, abs=1e-15)
    assert np.all(f[:, [0, 3]] == 1.0)    # C_DE and C_TLS do not vary


# -- the data set and its recovery ------------------------------------------------------

def _run(cli, *args, **kw):
    p = cli(*args, **kw)
    assert p.returncode == 0, p.stderr[-3000:]
    return p


@pytest.fixture(scope="session")
def data(shared, cli_session):
    """`cdasys synth tests/data/synth_quick.yaml` once per test session (for every
    parallel worker): (data folder, its output)."""
    def build(folder: Path) -> None:
        p = _run(cli_session, "synth", str(SPEC), "--out", str(folder / "data"), "--jobs",
                 "2", timeout=1200)
        (folder / "stdout.txt").write_text(p.stdout)
    folder = shared("synth", build)
    return folder / "data", (folder / "stdout.txt").read_text()


def test_the_users_synth_spec_is_the_tests_with_engines_to_steady_state():
    """models/calibration/synth.yaml (what a user runs) and the tests' quick spec: the
    same points, truth, noise and variation; the user's engines run to steady state."""
    from cdasys.systems.studies.synth import load_spec
    full, quick = load_spec(FULL_SPEC), load_spec(SPEC)
    assert full.engine_cycles is None and quick.engine_cycles == 6
    assert list(full.points) == list(quick.points) and len(full.points) == 10
    for n in full.points:
        assert full.points[n]["model"] == quick.points[n]["model"]
        assert {k: v.value for k, v in full.points[n]["overrides"].items()} == \
            {k: v.value for k, v in quick.points[n]["overrides"].items()}
    assert (full.truth, full.cycles, full.ccv, full.noise, full.seed) == \
        (quick.truth, quick.cycles, quick.ccv, quick.noise, quick.seed)


def test_synth_writes_the_data_set(data):
    out, stdout = data
    import yaml

    from cdasys.systems.studies.pressure_data import load_data
    d = load_data(out)
    assert len(d.points) == 10
    doc = yaml.safe_load((out / "dataset.yaml").read_text())
    assert doc["generated"]["engine_cycles"] == 6
    assert all(p["engine_converged"] is False for p in doc["points"].values())
    assert d.truth == {"C_DE": 1.15, "C_FKG": 1.5, "C_TFS": 0.85, "C_TLS": 1.3}
    assert {pt.mode for pt in d.points} == {4, 2}
    for pt in d.points:
        assert pt.cycles.shape == (100, 1440)
        assert pt.theta[0] == pytest.approx(-360.0) and pt.theta[-1] == pytest.approx(359.5)
        # the fired cycles differ from cycle to cycle, the compression does not
        peak = pt.cycles.max(axis=1)
        assert 0.005 < peak.std() / peak.mean() < 0.1
    # the closed cycle reproduces the engine model's own trace from its state at IVC
    errs = [float(line.split("engine ")[1].split(" bar")[0])
            for line in stdout.splitlines() if "closed cycle vs engine" in line]
    assert len(errs) == 10 and max(errs) < 0.1


#: six of the ten points for the fit: both modes, three speeds, EGR, late spark
FIT_POINTS = ["n1000_b2_4cyl", "n3000_b6_4cyl", "n2000_b4_egr15", "n2000_b4_late",
              "n1000_b2_cda", "n2000_b4_cda"]


@pytest.fixture
def calibration(data, tmp_path_factory, cli_module):
    """`cdasys calibrate DATA --jobs 2` (least squares, the cycle-to-cycle variation
    estimated) on six points of the synthetic data set."""
    base = tmp_path_factory.mktemp("cal")
    six = _subset(data[0], base / "six", FIT_POINTS)
    out = base / "report"
    p = _run(cli_module, "calibrate", str(six), "--jobs", "2", "--out", str(out),
             timeout=1200)
    return json.loads((out / "calibration.json").read_text()), out, p.stdout


def _subset(data: Path, folder: Path, keep: list[str]) -> Path:
    import yaml
    folder.mkdir()
    doc = yaml.safe_load((data / "dataset.yaml").read_text())
    doc["points"] = {k: doc["points"][k] for k in keep}
    for k in keep:
        shutil.copy(data / f"{k}.csv", folder / f"{k}.csv")
    (folder / "dataset.yaml").write_text(yaml.safe_dump(doc))
    return folder


def test_least_squares_recovers_the_known_multipliers(calibration):
    """Acceptance 3: each multiplier within 3 % of the truth (not the defaults), PcylMax
    RMSE below 0.6 bar and MFB50 RMSE below 0.4 deg in each mode (the paper's level)."""
    rep, _, _ = calibration
    lsq = rep["methods"]["lsq"]
    for m in MULTIPLIERS:
        assert abs(lsq["multipliers"][m] / rep["truth"][m] - 1) < 0.03, (m, lsq)
        assert abs(lsq["error_vs_truth"][m]) < 0.03
    for mode in ("normal", "CDA"):
        acc = lsq["accuracy"][mode]
        assert acc["PcylMax"]["RMSE"] < 0.6
        assert acc["MFB50"]["RMSE"] < 0.4
        assert acc["PcylMax"]["R2"] > 0.99
    # the cycle-to-cycle spread is estimated from the data (the generator's 0.03)
    assert lsq["ccv_sigma"] == pytest.approx(0.03, rel=0.1)


def test_gradient_fit_needs_far_fewer_runs_than_the_grid_search(data, tmp_path, cli):
    """Both methods on two points (one per mode: 4 cylinders, CDA), the plain
    mean-cycle objective, the paper's grid of 5 values per multiplier with one
    refinement (2 levels; the default is 4): least squares needs a small fraction of
    the grid's model runs and reaches a lower objective."""
    small = _subset(data[0], tmp_path / "small", ["n1000_b2_4cyl", "n2000_b4_cda"])
    out = tmp_path / "report"
    p = _run(cli, "calibrate", str(small), "--method", "both", "--ccv", "0", "--jobs",
             "2", "--grid-levels", "2", "--out", str(out), timeout=1200)
    rep = json.loads((out / "calibration.json").read_text())
    g, lsq = rep["methods"]["grid"], rep["methods"]["lsq"]
    assert g["model_runs"] == 2 * 5 ** 4 * 2
    assert lsq["model_runs"] + lsq["sensitivity_runs"] < g["model_runs"] / 20
    assert lsq["objective"] < g["objective"]
    assert lsq["wall_time"] > 0 and g["wall_time"] > 0     # reported (not a speed test)
    # the report: counts and times printed, the tables and the plot written
    line = next(ln for ln in p.stdout.splitlines() if re.match(r"\s+grid\s+[\d.]+\s", ln))
    assert str(g["model_runs"]) in line and line.rstrip().endswith("s")
    rows = (out / "accuracy.csv").read_text().splitlines()
    assert rows[0] == "method,mode,metric,unit,R2,RMSE,points"
    assert len(rows) == 1 + 2 * 2 * 5
    assert (out / "traces.png").stat().st_size > 20000


def test_calibration_on_dask_gives_the_local_result(data, tmp_path, cli):
    """Two points, least squares (mean-cycle objective), locally and through a real
    Dask scheduler with two workers on this machine: the same multipliers."""
    distributed = pytest.importorskip("distributed")
    small = _subset(data[0], tmp_path / "small", ["n1000_b2_4cyl", "n2000_b4_cda"])
    local = tmp_path / "local"
    _run(cli, "calibrate", str(small), "--ccv", "0", "--out", str(local))
    env_path = os.environ.get("PYTHONPATH")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        p = _run(cli, "calibrate", str(small), "--ccv", "0", "--out",
                 str(tmp_path / "dask"), "--scheduler", cluster.scheduler_address)
    assert "Dask at tcp://127.0.0.1" in p.stdout
    a = json.loads((local / "calibration.json").read_text())["methods"]["lsq"]
    b = json.loads((tmp_path / "dask" / "calibration.json").read_text())["methods"]["lsq"]
    for m in MULTIPLIERS:
        assert b["multipliers"][m] == pytest.approx(a["multipliers"][m], rel=1e-9)
    assert env_path == os.environ.get("PYTHONPATH")


# -- bad input: one line, file:line, exit 2 -----------------------------------------------

DATASET = """engine: {{bore: 72 mm, stroke: 97 mm, rod: 152.2 mm, cr: 12}}
points:
  p1:
    file: p1.csv
    speed: {speed}
    spark_advance: 17.5 deg
    ivc: -150 deg
    evo: 140 deg
    trapped_mass: 138 mg
    fuel_mass: 7.8 mg
    burned_gas_fraction: 0.1
"""


def _csv(path: Path, rows: int = 1440, ragged: bool = False) -> None:
    th = np.arange(-360, 360, 0.5)[:rows]
    lines = ["crank_angle [deg],cycle_1 [bar],cycle_2 [bar]"]
    for k, t in enumerate(th):
        lines.append(f"{t},1.0,1.0" + (",2.0" if ragged and k == 5 else ""))
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("case, speed, expect", [
    ("unit", "1000 kg", "dataset.yaml:5: point p1: speed: expected a value in rad/s"),
    ("ragged", "1000 rpm", "p1.csv:7: 4 values in a row of 3 columns"),
    ("short", "1000 rpm", "p1.csv: the file covers 100 deg, not a cycle"),
])
def test_bad_data_set_is_one_line(tmp_path, cli, case, speed, expect):
    (tmp_path / "dataset.yaml").write_text(DATASET.format(speed=speed))
    _csv(tmp_path / "p1.csv", rows=201 if case == "short" else 1440,
         ragged=case == "ragged")
    p = cli("calibrate", str(tmp_path), "--out", str(tmp_path / "out"))
    assert p.returncode == 2
    err = p.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert expect in err


def test_bad_synth_spec_is_one_line(tmp_path, cli):
    f = tmp_path / "s.yaml"
    f.write_text("truth: {C_TFS: 1.2, C_XYZ: 1}\npoints:\n  a: {model: ../x.yaml}\n")
    p = cli("synth", str(f), "--out", str(tmp_path / "d"))
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1
    assert "s.yaml:1: truth.C_XYZ is not a flame multiplier" in p.stderr
