"""Shared helpers for the tests: run the cdasys command as a user would."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"


@pytest.fixture(autouse=True, scope="session")
def _cache(tmp_path_factory, worker_id):
    """The test session compiles into its own cache folder (one for all its parallel
    workers: a model compiles once, the others wait for it)."""
    old = os.environ.get("CDASYS_CACHE")
    base = tmp_path_factory.getbasetemp()
    os.environ["CDASYS_CACHE"] = str((base.parent if worker_id != "master" else base)
                                     / "cache")
    yield
    if old is None:
        os.environ.pop("CDASYS_CACHE", None)
    else:
        os.environ["CDASYS_CACHE"] = old


def run_cli(*args: str, cwd: Path | None = None,
            timeout: float = 600) -> subprocess.CompletedProcess:
    """Run the installed `cdasys` command (or `python -m cdasys` without an install) in
    a fresh process and capture its output."""
    env = dict(os.environ)
    env.setdefault("MPLBACKEND", "Agg")
    exe = Path(sys.executable).parent / "cdasys"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "cdasys"]
    return subprocess.run([*cmd, *args], cwd=cwd or ROOT, capture_output=True, text=True,
                          timeout=timeout, env=env)


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture
def cli():
    """The cdasys command in a subprocess: cli("run", "file.yaml") -> CompletedProcess."""
    return run_cli


@pytest.fixture
def netlist(tmp_path):
    """Write a netlist file into the test's folder: netlist("x.yaml", text) -> Path."""
    def _w(name: str, text: str) -> Path:
        return write(tmp_path, name, text)
    return _w


@pytest.fixture
def models() -> Path:
    return MODELS


@pytest.fixture(scope="module")
def cli_module():
    """The cdasys command, for module-scoped fixtures."""
    return run_cli


def _run_model(tmp_path_factory, model: str, *sets: str) -> tuple[dict, Path]:
    import json
    out = tmp_path_factory.mktemp(Path(model).stem) / "run"
    args = ["run", model, "--out", str(out), "--no-progress"]
    for x in sets:
        args += ["--set", x]
    p = run_cli(*args)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads((out / "summary.json").read_text()), out


@pytest.fixture(scope="session")
def normal_run(tmp_path_factory):
    """`cdasys run models/normal.yaml` once per test session: (summary, run folder)."""
    return _run_model(tmp_path_factory, "models/normal.yaml")


@pytest.fixture(scope="session")
def cda_study(tmp_path_factory):
    """`cdasys run models/cda.yaml` (the main job: the MHSG study) once per test session:
    (study summary, its folder, what it printed)."""
    import json
    out = tmp_path_factory.mktemp("cda") / "run"
    p = run_cli("run", "models/cda.yaml", "--out", str(out), "--no-progress")
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads((out / "summary.json").read_text()), out, p.stdout


@pytest.fixture(scope="session")
def cda_run(cda_study):
    """The CDA engine without the MHSG, from the main job: (summary, run folder)."""
    import json
    folder = cda_study[1] / "none"
    return json.loads((folder / "summary.json").read_text()), folder


@pytest.fixture(scope="session")
def timeseries():
    """Read a run folder's results store into {name: array}, with "time" and (engine
    runs) "crank angle" [deg]."""
    def _read(folder: Path) -> dict:
        import numpy as np

        from cdasys import open_result
        r = open_result(folder)
        out = {"time": r.time, **r.signals}
        if r.angle is not None:
            out["crank angle"] = np.degrees(r.angle)
        return out
    return _read


# -- on parallel workers (pytest-xdist, `-n auto --dist loadgroup` in pyproject.toml) --
#: fixtures a test session builds once and many tests read: the tests that use one run
#: on the same worker (else each worker would build its own: the main job twice)
SHARED = {"cda_study": "engine_runs", "cda_run": "engine_runs", "normal_run": "engine_runs"}
#: module fixtures that cost a simulation: their module's tests stay together
MODULE_SHARED = {"cc", "cda_tight", "point_runs"}


def shared_once(tmp_path_factory, worker_id: str, name: str, build) -> Path:
    """A folder built once per test session for all its parallel workers: the first
    worker to ask builds it (`build(folder)`), the others wait for it (a file lock)."""
    import fcntl
    base = tmp_path_factory.getbasetemp()
    root = base.parent if worker_id != "master" else base
    folder, done = root / name, root / f"{name}.done"
    with open(root / f"{name}.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not done.exists():
                build(folder)
                done.write_text("ok")
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return folder


def pytest_collection_modifyitems(config, items):
    for item in items:
        names = set(getattr(item, "fixturenames", ()))
        group = next((g for f, g in SHARED.items() if f in names), None)
        if group is None and names & MODULE_SHARED:
            group = f"module:{item.module.__name__}"
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))


@pytest.fixture(scope="session")
def shared(tmp_path_factory, worker_id):
    """shared(name, build) -> a folder built once for the session's workers."""
    return lambda name, build: shared_once(tmp_path_factory, worker_id, name, build)


@pytest.fixture(scope="session")
def cli_session():
    """The cdasys command, for session-scoped fixtures."""
    return run_cli


#: a discrete PI holding an inertia's speed against a viscous load (time domain), a
#: template of {T} (period and output interval), {k}, {Ti}, {J}, {b}, {stop}
PI_LOOP = """
description: A discrete PI holds the speed of an inertia against a viscous load.
components:
  setpoint: {{type: Step, params: {{height: 100 rad/s, start_time: 0 s}}}}
  pi: {{type: DiscretePI, params: {{period: {T} s, k: {k} N*m*s/rad, Ti: {Ti} s,
                                 u_unit: rad/s, y_unit: N*m}}}}
  motor: {{type: Torque}}
  J: {{type: Inertia, params: {{J: {J} kg*m^2}}}}
  load: {{type: Damper, params: {{d: {b} N*m*s/rad}}}}
  ground: {{type: Fixed}}
  speed: {{type: SpeedSensor}}
connections:
  - [setpoint.y, pi.u_s]
  - [speed.w, pi.u_m]
  - [pi.y, motor.tau]
  - [motor.flange, J.flange_a, speed.flange]
  - [J.flange_b, load.flange_a]
  - [load.flange_b, ground.flange]
experiment: {{stop_time: {stop} s, output_interval: {T} s, rtol: 1e-10, atol: 1e-12}}
"""


@pytest.fixture
def pi_loop() -> str:
    """The PI loop netlist template above (tests/test_sampled.py, test_cvode_c.py)."""
    return PI_LOOP


@pytest.fixture
def published_fmep():
    """Sandoval and Heywood's FMEP [bar] of the paper's engine at a run's speed and mean
    manifold pressure, from its summary's engine section
    (components/engine/friction_model.py)."""
    import math

    from cdasys.components.engine.friction_model import ENGINE_DESIGN, sandoval_heywood_fmep

    def fmep(e: dict) -> float:
        p = sum(v["value"] for v in e["MAP"].values()) / len(e["MAP"]) * 1e5
        w = e["speed"]["value"] * 2 * math.pi / 60
        return float(sandoval_heywood_fmep(ENGINE_DESIGN, w, p)["total"]) / 1e5
    return fmep
