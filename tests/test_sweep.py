"""Sweeps (issue 6): local and Dask runs give the same table, an interrupted or killed
sweep keeps every finished point and resumes without computing one twice, a failed point
is recorded and the sweep goes on."""

from __future__ import annotations

import contextlib
import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

SWEEP = """
description: two inertias on a spring, over the second inertia and the stiffness
model: {model}
grid:
  J2.J: "[0.2, 0.3, 0.5] kg*m^2"
  spring.c: ["500 N*m/rad", "1000 N*m/rad"]
set: {{experiment.stop_time: {stop} s}}
"""


def _sweep(tmp_path: Path, stop: float = 0.5, name: str = "s.yaml") -> Path:
    f = tmp_path / name
    f.write_text(SWEEP.format(model=ROOT / "models/examples/two_inertias.yaml", stop=stop))
    return f


def _table(out: Path) -> list[dict[str, str]]:
    with open(out / "sweep.csv") as fh:
        return list(csv.DictReader(fh))


def test_local_sweep_writes_a_row_per_point(tmp_path, cli):
    f = _sweep(tmp_path)
    p = cli("sweep", str(f), "--out", str(tmp_path / "out"), "--jobs", "2",
                "--no-progress")
    assert p.returncode == 0, p.stderr
    rows = _table(tmp_path / "out")
    assert [(r["J2.J [kg*m^2]"], r["spring.c [N*m/rad]"]) for r in rows] == [
        ("0.2", "500.0"), ("0.2", "1000.0"), ("0.3", "500.0"), ("0.3", "1000.0"),
        ("0.5", "500.0"), ("0.5", "1000.0")]
    assert all(r["status"] == "ok" for r in rows)
    # each point is the run of the model with its overrides: momentum of the two
    # inertias after the step, J1 w1 + J2 w2 = 10 N m x (0.5 - 0.1) s (torque impulse)
    for r in rows:
        J2 = float(r["J2.J [kg*m^2]"])
        mom = 0.15 * float(r["J1.w.final [rad/s]"]) + J2 * float(r["J2.w.final [rad/s]"])
        assert mom == pytest.approx(10 * 0.4, rel=1e-6)
    # again: nothing to compute
    p = cli("sweep", str(f), "--out", str(tmp_path / "out"), "--no-progress")
    assert p.returncode == 0 and "computed 0 points, reused 6" in p.stdout


def test_dask_cluster_gives_the_same_table(tmp_path, cli):
    distributed = pytest.importorskip("distributed")
    f = _sweep(tmp_path)
    local = cli("sweep", str(f), "--out", str(tmp_path / "local"), "--no-progress")
    assert local.returncode == 0, local.stderr
    env_path = os.environ.get("PYTHONPATH")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert len(cluster.workers) == 2
        p = cli("sweep", str(f), "--out", str(tmp_path / "dask"), "--scheduler",
                    cluster.scheduler_address, "--no-progress")
    assert p.returncode == 0, p.stderr
    assert "on tcp://127.0.0.1" in p.stdout
    assert _table(tmp_path / "dask") == _table(tmp_path / "local")
    assert env_path == os.environ.get("PYTHONPATH")


def _start(f: Path, out: Path, jobs: int = 1) -> subprocess.Popen:
    exe = Path(sys.executable).parent / "cdasys"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "cdasys"]
    # Ctrl-C as in a terminal: SIGINT handled by default in the sweep, also when this
    # test runs in a background job (whose shell makes its children ignore SIGINT)
    return subprocess.Popen([*cmd, "sweep", str(f), "--out", str(out), "--jobs", str(jobs),
                             "--no-progress"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env={**os.environ, "MPLBACKEND": "Agg"},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for_points(out: Path, n: int, proc: subprocess.Popen, timeout: float = 300
                     ) -> list[Path]:
    t0 = time.time()
    while time.time() - t0 < timeout:
        done = sorted((out / "points").glob("*.json")) if (out / "points").exists() else []
        if len(done) >= n:
            return done
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError("the sweep did not finish points in time")


@pytest.mark.parametrize("how", ["kill", "interrupt"])
def test_interrupted_sweep_keeps_every_finished_point(tmp_path, how, cli):
    """Kill the sweep (SIGKILL of its process group, or Ctrl-C = SIGINT) after two
    points; the second run computes exactly the missing points, and the final table
    equals an uninterrupted run's."""
    f = _sweep(tmp_path, stop=8.0)
    out = tmp_path / "out"
    proc = _start(f, out)
    _wait_for_points(out, 2, proc)
    if how == "kill":
        os.killpg(proc.pid, signal.SIGKILL)
    else:
        os.killpg(proc.pid, signal.SIGINT)        # Ctrl-C in a terminal
    stdout, stderr = proc.communicate(timeout=120)
    if how == "interrupt":
        assert proc.returncode == 130, stderr
        assert "interrupted" in stderr and "Traceback" not in stderr
    kept = sorted(p.name for p in (out / "points").glob("*.json"))
    assert 2 <= len(kept) < 6
    p = cli("sweep", str(f), "--out", str(out), "--no-progress")
    assert p.returncode == 0, p.stderr
    assert f"computed {6 - len(kept)} points, reused {len(kept)}" in p.stdout
    full = cli("sweep", str(f), "--out", str(tmp_path / "full"), "--no-progress")
    assert full.returncode == 0
    assert _table(out) == _table(tmp_path / "full")


def test_sigint_to_the_sweep_alone_stops_its_workers(tmp_path):
    """SIGINT to the sweep process only (`kill -INT`, a batch system's cancel), not to
    its workers: it stops them and exits at once instead of waiting for their points
    (each of which runs for minutes here)."""
    f = _sweep(tmp_path, stop=2000.0)
    out = tmp_path / "out"
    proc = _start(f, out, jobs=2)
    try:
        time.sleep(8.0)                            # the workers are on their first points
        assert proc.poll() is None, proc.communicate()
        os.kill(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)    # nothing left behind if it hangs
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr


def test_a_failed_point_is_recorded_and_the_sweep_goes_on(tmp_path, cli):
    f = tmp_path / "bad.yaml"
    f.write_text(SWEEP.format(model=ROOT / "models/examples/two_inertias.yaml", stop=0.2)
                 .replace('"[0.2, 0.3, 0.5] kg*m^2"', '"[0.2, -1, 0.5] kg*m^2"'))
    p = cli("sweep", str(f), "--out", str(tmp_path / "out"), "--no-progress")
    assert p.returncode == 3
    rows = _table(tmp_path / "out")
    status = [r["status"] for r in rows]
    assert status == ["ok", "ok", "failed", "failed", "ok", "ok"]
    err = rows[2]["error"]
    assert "J2 (Inertia), parameter J must be > 0" in err and f"{f}:5" in err, err
    assert "failed: J2.J=-1" in p.stdout


def test_bad_sweep_file_is_one_line(tmp_path, cli):
    f = tmp_path / "x.yaml"
    f.write_text("model: nowhere.yaml\ngrid: {speed: '[1000] rpm'}\n")
    p = cli("sweep", str(f))
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "x.yaml:1" in p.stderr and "not found" in p.stderr
    f.write_text(f"model: {ROOT / 'models/cda.yaml'}\ngrids: {{speed: '[1000] rpm'}}\n")
    p = cli("sweep", str(f))
    assert p.returncode == 2 and "did you mean 'grid'" in p.stderr


def test_workers_stop_their_tasks_on_an_error():
    """An error (or an interrupt) in the `with Workers(...)` block of the calibration
    stops the worker processes now: the program exits without waiting for the tasks
    they run (here a 120 s sleep beside a task that fails at once)."""
    code = ("import time\n"
            "from cdasys.systems.studies.parallel import Workers\n"
            "try:\n"
            "    with Workers(2) as w:\n"
            "        w.map(time.sleep, [('not a number',), (120,)])\n"
            "except TypeError:\n"
            "    print('failed as expected')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60, cwd=ROOT)
    assert p.returncode == 0 and "failed as expected" in p.stdout, p.stderr


def test_ctrl_c_that_lands_in_a_finalizer_is_not_lost():
    """A Ctrl-C raised inside an object's __del__ (a process pool's pipe being
    collected) cannot propagate there: Python printed it with a traceback and lost it
    (seen once in the interrupted-sweep test). The command's hook gives it back to the
    main thread: it is raised at the next safe point, and nothing is printed."""
    code = ("import sys, time\n"
            "from cdasys import cli\n"
            "sys.unraisablehook = cli._interrupt_in_finalizer\n"
            "class X:\n"
            "    def __del__(self):\n"
            "        raise KeyboardInterrupt\n"
            "try:\n"
            "    X()\n"
            "    for _ in range(2000):\n"
            "        time.sleep(0.001)\n"
            "    print('lost')\n"
            "except KeyboardInterrupt:\n"
            "    print('raised')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert p.stdout.strip() == "raised", (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr


@pytest.mark.xdist_group("engine_runs")
def test_sweep_with_a_reference_model_gives_the_fuel_benefit(tmp_path, cli):
    """A CDA point with normal mode as the sweep's reference: the reference runs at the
    same point (its own run folder), and the fuel benefit of CDA is 1 - BSFC_charged /
    BSFC of normal mode. At 1000 rpm, 2 bar it is positive: two cylinders at twice the
    load breathe through a wider throttle, with less pumping work (what CDA is for)."""
    f = tmp_path / "ref.yaml"
    f.write_text(f"model: {ROOT / 'models/cda.yaml'}\n"
                 f"reference: {ROOT / 'models/normal.yaml'}\n"
                 "grid: {speed: '[1000] rpm'}\nmethods: [none]\n")
    out = tmp_path / "out"
    p = cli("sweep", str(f), "--out", str(out), "--no-progress")
    assert p.returncode == 0, p.stderr[-2000:]
    (row,) = _table(out)
    assert row["status"] == "ok"
    b_ref, b_cda = float(row["reference.BSFC [g/kWh]"]), float(row["none.BSFC [g/kWh]"])
    assert float(row["none.fuel_benefit [1]"]) == pytest.approx(
        1 - float(row["none.BSFC_charged [g/kWh]"]) / b_ref, rel=1e-9)
    assert b_cda < b_ref
    assert (out / "points" / "speed=1000rpm" / "reference" / "summary.json").exists()
    f.write_text(f"model: {ROOT / 'models/cda.yaml'}\nreference: nowhere.yaml\n"
                 "grid: {speed: '[1000] rpm'}\n")
    p = cli("sweep", str(f), "--out", str(tmp_path / "o2"))
    assert p.returncode == 2 and "ref.yaml:2" in p.stderr and "not found" in p.stderr
