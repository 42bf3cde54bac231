"""The run folder as an engineer uses it (issue 14, and the run-time part of issue 13):
the results store read by xarray and cdasys.open_result, the dsres .mat read by DyMat,
CSV on request, provenance, outputs without recompiling, progress and messages in a
pipe, failed and interrupted runs that keep their results, safe run folders."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import cdasys
from cdasys.solver.store import open_result

ROOT = Path(__file__).resolve().parent.parent
TWO = ROOT / "models/examples/two_inertias.yaml"

CYCLE = """
description: A block sampled once per engine cycle records a sine over the cycle and
  plays it back as a crank-angle table in the next.
components:
  crank: {type: ConstantSpeed, params: {w_fixed: 100 rad/s}}
  angle: {type: AngleSensor}
  wave: {type: Sine, params: {amplitude: 1, f: 15.915494309189533 Hz}}
  rec: {type: CycleProfileRecorder, params: {period: 720 deg, n: 1440}}
  play: {type: ProfileSource, params: {n: 1440}}
connections:
  - [crank.flange, angle.flange]
  - [wave.y, rec.u]
  - [rec.profile, play.table]
  - [angle.phi, play.angle]
experiment: {domain: crank, crank: crank.phi, cycles: CYCLES, output_angle: 0.5 deg}
"""

BLOWUP_LIB = '''
from cdasys.components.base import Component, Parameter, Variable, der, eq


class BlowUp(Component):
    """dx/dt = x^2 / T, x(0) = 1: x = 1 / (1 - t/T), infinite at t = T."""

    T = Parameter("s", 1.0, "time to blow up")
    x = Variable("1", 1.0, "the state")

    def equations(self):
        return [eq(self.T * der(self.x), self.x ** 2)]
'''

BLOWUP = """
library: [blowup.py]
components:
  b: {type: BlowUp}
experiment: {stop_time: 2 s, output_interval: 1 ms, max_num_steps: 3000}
"""


def cycle_model(netlist, cycles: int = 3) -> Path:
    return netlist("cycle.yaml", CYCLE.replace("CYCLES", str(cycles)))


def test_store_and_mat_hold_the_result_read_by_xarray_and_dymat(netlist, tmp_path):
    """Engine layout (cycle x crank angle) read by xarray, open_result and DyMat."""
    import DyMat
    import xarray as xr
    res = cdasys.run(cycle_model(netlist, 2), out=tmp_path / "run", mat=True,
                     progress=False)
    with xr.open_dataset(tmp_path / "run/results.nc", engine="h5netcdf") as ds:
        assert dict(ds.sizes) == {"cycle": 2, "crank_angle": 1441}
        assert ds["crank_angle"].values[-1] == 720.0
        K = 1440
        for n in res.names():
            v = ds[n].values
            for c in range(2):     # row c is samples c*K ... (c+1)*K of the run
                np.testing.assert_array_equal(v[c], res[n][c * K:(c + 1) * K + 1])
            assert ds[n].attrs["units"] == res.unit(n)
        np.testing.assert_array_equal(ds["time"].values.ravel()[:K], res.time[:K])
    back = open_result(tmp_path / "run")
    assert back.names() == res.names() and back.units == res.units
    for n in res.names():
        np.testing.assert_array_equal(back[n], res[n])
    np.testing.assert_array_equal(back.angle, res.angle)
    d = DyMat.DyMatFile(str(tmp_path / "run/timeseries.mat"))
    assert set(d.names()) == set(res.names())
    for n in res.names():
        v = res[n]
        want = v[[0, -1]] if np.all(v == v[0]) else v    # constants: start and end
        np.testing.assert_array_equal(d.data(n), want)
        assert d.description(n).endswith(f"[{res.unit(n)}]")
    np.testing.assert_array_equal(d.abscissa("play.y", valuesOnly=True), res.time)


def test_time_run_store_csv_and_units(tmp_path):
    import pandas as pd
    import xarray as xr
    res = cdasys.run(TWO, out=tmp_path / "run", progress=False)
    ds = xr.open_dataset(tmp_path / "run/results.nc", engine="h5netcdf")
    np.testing.assert_array_equal(ds["J1.w"].values, res["J1.w"])
    np.testing.assert_array_equal(ds["time"].values, res.time)
    assert ds["spring.tau"].attrs["units"] == "N*m" == res.unit("spring.tau")
    ds.close()
    assert not (tmp_path / "run/timeseries.csv").exists()      # CSV only on request
    res.write_csv(tmp_path / "t.csv", ["J1.w", "spring.tau"])
    df = pd.read_csv(tmp_path / "t.csv", index_col=0)
    assert list(df.columns) == ["J1.w [rad/s]", "spring.tau [N*m]"]
    np.testing.assert_array_equal(df["J1.w [rad/s]"].to_numpy(), res["J1.w"])  # lossless
    assert res.to_pandas().attrs["units"]["J1.w"] == "rad/s"


def test_cli_csv_of_named_signals(cli, tmp_path):
    p = cli("run", str(TWO), "--out", str(tmp_path / "r"), "--csv", "J1.*,spring.tau")
    assert p.returncode == 0, p.stderr
    head = (tmp_path / "r/timeseries.csv").read_text().splitlines()[0].split(",")
    assert head[0] == "time [s]" and "spring.tau [N*m]" in head
    assert all(h.startswith(("J1.", "spring.tau", "time")) for h in head)


def test_a_new_output_selection_does_not_recompile_the_model(tmp_path, monkeypatch):
    monkeypatch.setenv("CDASYS_CACHE", str(tmp_path / "cache"))
    for sel in (["J1.*"], ["J2.*", "spring.*"]):
        cdasys.load(TWO, {"experiment.outputs": sel}).simulate(compiled=True,
                                                              progress=False)
    libs = sorted(p.name for p in (tmp_path / "cache").glob("*.so"))
    assert len([n for n in libs if not n.startswith("out-")]) == 1, libs   # one DAE
    assert len([n for n in libs if n.startswith("out-")]) == 2, libs       # two outputs


def test_summary_has_provenance_overrides_status_and_units(cli, tmp_path):
    out = tmp_path / "r"
    p = cli("run", str(TWO), "--out", str(out), "--set", "J2.J=0.5 kg*m^2",
            "--set", "experiment.stop_time=0.5 s")
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "summary.json").read_text())
    pv = s["provenance"]
    assert pv["overrides"] == {"J2.J": "0.5 kg*m^2", "experiment.stop_time": "0.5 s"}
    assert pv["cdasys_version"] == cdasys.__version__
    assert "--set" in pv["command_line"] and len(pv["model_hash"]) == 16
    assert s["status"] == "completed"
    assert s["figures"]["spring.tau"]["unit"] == "N*m"
    assert "J2.J=0.5 kg*m^2" in p.stdout              # the printed summary says it too
    import xarray as xr
    with xr.open_dataset(out / "results.nc", engine="h5netcdf") as ds:
        assert json.loads(ds.attrs["provenance"])["overrides"] == pv["overrides"]
        assert ds.attrs["cdasys_version"] == cdasys.__version__


def test_version_and_quiet(cli, tmp_path):
    p = cli("--version")
    assert p.returncode == 0 and cdasys.__version__ in p.stdout
    p = cli("-q", "run", str(TWO), "--out", str(tmp_path / "q"))
    assert p.returncode == 0 and p.stderr == "", p.stderr


def test_the_users_matplotlib_backend_is_left_alone(tmp_path):
    code = ("import matplotlib; matplotlib.use('svg'); import cdasys; "
            f"cdasys.run({str(TWO)!r}, out={str(tmp_path / 'r')!r}, progress=False); "
            "print(matplotlib.get_backend())")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT, env={**os.environ, "MPLBACKEND": ""})
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().lower() == "svg"


def test_a_failed_run_keeps_its_states_up_to_the_failure(cli, netlist, tmp_path):
    netlist("blowup.py", BLOWUP_LIB)
    f = netlist("bu.yaml", BLOWUP)
    p = cli("run", str(f), "--out", str(tmp_path / "r"))
    assert p.returncode == 1
    err = [ln for ln in p.stderr.splitlines() if not ln.startswith("cdasys: ")]
    assert len(err) == 1 and err[0].startswith("error: simulation failed"), p.stderr
    s = json.loads((tmp_path / "r/summary.json").read_text())
    assert s["status"] == "failed" and "simulation failed at t = 0.99" in s["reason"]
    r = open_result(tmp_path / "r")
    # one segment (no events): before, only t = 0 was kept
    assert r.time[-1] > 0.95 and len(r.time) > 950
    t = r.time
    ok = t < 0.9                       # the exact solution, away from the singularity
    np.testing.assert_allclose(r["b.x"][ok], 1 / (1 - t[ok]), rtol=1e-3)


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    exe = Path(sys.executable).parent / "cdasys"
    return subprocess.Popen([str(exe), *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "MPLBACKEND": "Agg"})


def test_piped_run_shows_phases_and_progress_and_ctrl_c_is_an_interrupt(netlist,
                                                                         tmp_path):
    # the signals the test reads (the default, every variable, is the 1440 values of the
    # recorded table besides: 14 GB of samples for the 600 cycles a second computes)
    f = netlist("cycle.yaml", CYCLE.replace("CYCLES", "5000").replace(
        "output_angle: 0.5 deg}", "output_angle: 0.5 deg, outputs: [play.y, wave.y]}"))
    proc = _start(["run", str(f), "--out", str(tmp_path / "r")], tmp_path)
    seen: list[str] = []
    t0 = time.monotonic()
    assert proc.stderr is not None
    for line in proc.stderr:          # read while the run goes on: lines are flushed
        seen.append(line)
        done = re.search(r"([0-9.]+)/\S+ cycles", line)
        if done and float(done.group(1)) >= 1.2:   # progress lines, past a cycle
            break
        assert time.monotonic() - t0 < 300, seen
    assert any("pipeline:" in ln for ln in seen) and any("integration:" in ln
                                                          for ln in seen), seen
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "simulation failed" not in err
    s = json.loads((tmp_path / "r/summary.json").read_text())
    assert s["status"] == "interrupted"
    r = open_result(tmp_path / "r")
    assert r.angle[-1] >= 2 * np.pi * (1 - 1e-9)      # the cycles done are kept


def test_a_run_whose_signals_would_not_fit_in_memory_is_refused(netlist, tmp_path,
                                                                 monkeypatch, capsys):
    """5000 cycles of every variable of the cycle model (1452 signals, 7.2 million
    samples: 84 GB) against a budget of 1 GB: a one-line error with the line and the
    fix before anything runs, exit 2, not a process the system kills with nothing
    written; with the signals asked for it runs."""
    from cdasys import cli
    from cdasys.systems import model as model_mod
    monkeypatch.setattr(model_mod, "memory_budget", lambda: 1e9)
    f = netlist("big.yaml", CYCLE.replace("CYCLES", "5000"))
    assert cli.main(["run", str(f), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "big.yaml:" in err and "GB" in err
    assert "experiment.outputs" in err
    f = netlist("small.yaml", CYCLE.replace("CYCLES", "3").replace(
        "output_angle: 0.5 deg}", "output_angle: 0.5 deg, outputs: [play.y]}"))
    assert cli.main(["-q", "run", str(f), "--out", str(tmp_path / "s"),
                     "--no-progress"]) == 0


def test_interrupt_while_writing_leaves_no_truncated_file(tmp_path, monkeypatch):
    import h5py

    from cdasys import cli
    real = h5py.h5d.create
    calls = {"n": 0}

    def flaky(*a, **k):
        calls["n"] += 1
        if calls["n"] > 2:
            raise KeyboardInterrupt
        return real(*a, **k)
    monkeypatch.setattr(h5py.h5d, "create", flaky)
    out = tmp_path / "r"
    assert cli.main(["-q", "run", str(TWO), "--out", str(out), "--no-progress"]) == 130
    assert not (out / "results.nc").exists()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and "results.nc" in s["reason"]


def test_out_folders_are_safe(cli, tmp_path):
    out = tmp_path / "r"
    assert cli("run", str(TWO), "--out", str(out)).returncode == 0
    p = cli("run", str(TWO), "--out", str(out))
    assert p.returncode == 2 and "not empty" in p.stderr and "--force" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1   # one line of error (issue 13)
    p = cli("run", str(TWO), "--out", str(out), "--force", "--set", "J2.J=1 kg*m^2")
    assert p.returncode == 0, p.stderr
    assert json.loads((out / "summary.json").read_text())["provenance"]["overrides"]
    (tmp_path / "afile").write_text("x")
    p = cli("run", str(TWO), "--out", str(tmp_path / "afile/sub"))
    assert p.returncode == 2 and "integration" not in p.stderr    # before the run
    assert p.stderr.strip().splitlines()[-1].startswith("error: cannot create the run")


def test_concurrent_runs_never_share_a_folder(tmp_path):
    from cdasys.systems.run import reserve_run_dir
    got: list[Path] = []
    ths = [threading.Thread(target=lambda: got.append(reserve_run_dir(tmp_path / "m")))
           for _ in range(8)]
    for t in ths:
        t.start()
    for t in ths:
        t.join()
    assert len(set(got)) == 8
    procs = [_start(["-q", "run", str(TWO)], tmp_path) for _ in range(2)]
    for p in procs:
        p.communicate(timeout=300)
        assert p.returncode == 0
    folders = sorted((tmp_path / "runs").iterdir())
    assert [f.name for f in folders] == ["two_inertias", "two_inertias-2"]
    for f in folders:
        assert open_result(f).time[-1] == pytest.approx(2.0)


def test_bench_library_components_and_graph_folder(cli, netlist, tmp_path):
    from cdasys.testing import Bench
    lib = netlist("blowup.py", BLOWUP_LIB)
    r = Bench("BlowUp", library=lib, T="10 s").simulate("1 s")
    assert r["dut.x"][-1] == pytest.approx(1 / (1 - 0.1), rel=1e-4)
    p = cli("components", "--library", str(lib))
    assert p.returncode == 0 and "BlowUp" in p.stdout and "Inertia" not in p.stdout
    p = cli("graph", str(TWO), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "runs/two_inertias_graph.png").exists()
    assert not list(tmp_path.glob("*.png"))


# -- the writer of results.nc, the plots, the study's controllers in parallel -----------

def _engine_result(cycles: float = 2.5, names: int = 4):
    """A Result on the 0.5 deg crank-angle grid, ending inside a cycle (padded)."""
    from cdasys.solver.results import Result
    rng = np.random.default_rng(1)
    n = int(round(cycles * 1440)) + 1
    angle = np.arange(n) * np.radians(0.5)
    sig = {f"s{i}.x": rng.normal(size=n) * 10 ** i for i in range(names)}
    sig["k.c"] = np.full(n, 3.0)
    units = {k: "N*m" for k in sig} | {"k.c": "1"}
    return Result(time=angle / 100.0, signals=sig, units=units, angle=angle,
                  descriptions={k: f"signal {k}" for k in sig},
                  summary={"status": "completed", "model": "m.yaml"})


def test_store_is_the_netcdf4_file_that_xarray_writes(tmp_path, monkeypatch):
    """results.nc is written with h5py directly (chunks deflated on threads): the same
    Dataset as xarray writes through h5netcdf, for the engine layout (a padded last
    cycle, several chunks a signal) and the time layout."""
    import h5py
    import xarray as xr

    from cdasys.solver import store
    from cdasys.solver.results import Result
    monkeypatch.setattr(store, "CHUNK_BYTES", 2 * 1441 * 8)     # 2 cycles a chunk
    eng = _engine_result()
    t = np.linspace(0, 1, 1001)
    timed = Result(time=t, signals={"a.w": np.sin(t), "b.p": np.cos(t) * 1e5},
                   units={"a.w": "rad/s", "b.p": "Pa"}, summary={"status": "completed"})
    for name, res in (("engine", eng), ("time", timed)):
        ours, theirs = tmp_path / f"{name}.nc", tmp_path / f"{name}-xr.nc"
        store.write_store(res, ours)
        ds = res.to_xarray()
        ds.to_netcdf(theirs, engine="h5netcdf", encoding={
            v: {"_FillValue": None} for v in [*ds.data_vars, *ds.coords]})
        with xr.open_dataset(ours, engine="h5netcdf") as a, \
                xr.open_dataset(theirs, engine="h5netcdf") as b:
            xr.testing.assert_identical(a, b)
        back = open_result(ours)
        for n in res.names():
            np.testing.assert_array_equal(back[n], res[n])
        np.testing.assert_array_equal(back.time, res.time)
    with h5py.File(tmp_path / "engine.nc") as f:
        v = f["s1.x"]
        assert v.chunks == (2, 1441) and v.compression == "gzip" and v.shuffle
        assert v.shape == (3, 1441) and np.isnan(v[2, -1])      # the padding
        assert f["cycle"].attrs["_Netcdf4Dimid"] == 0
        assert "_NCProperties" in f.attrs


PLOT_JOBS = """
import os, sys, threading
from pathlib import Path
import numpy as np
from cdasys.solver.plots import draw_in_processes, finish_drawing, new_figure, save
out = Path(sys.argv[1])
parent = os.getpid()

def png(name):
    fig, ax = new_figure()
    ax.plot(np.arange(10), label="x")
    ax.legend()
    save(fig, out / name)
    return [name]

def boom():
    raise ValueError("no such signal")

def dies():
    if os.getpid() != parent:
        os._exit(3)        # the process drawing it dies
    return png("dies.png")

jobs = [("a.png", lambda: png("a.png")), ("bad.png", boom), ("dies.png", dies),
        ("b.png", lambda: png("b.png"))]
h = draw_in_processes(jobs, 2)
assert h is not None
print(finish_drawing(h))
stop = threading.Event()               # another thread alive: no fork
th = threading.Thread(target=stop.wait)
th.start()
print(draw_in_processes(jobs, 2))
stop.set()
th.join()
"""


def test_plots_drawn_in_processes_keep_order_errors_and_survive_a_dead_process(tmp_path):
    """Plot jobs in forked processes: the files in the order of the jobs, a failing
    figure reported, a figure whose process died drawn again by the parent; no fork
    with another thread alive (a notebook's kernel)."""
    p = subprocess.run([sys.executable, "-c", PLOT_JOBS, str(tmp_path)],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    first, second = p.stdout.strip().splitlines()
    assert first == ("(['a.png', 'dies.png', 'b.png'], "
                     "['bad.png: ValueError: no such signal'])")
    assert second == "None"
    assert all((tmp_path / f).stat().st_size > 1000 for f in ("a.png", "b.png", "dies.png"))
    assert not list(tmp_path.glob(".*.tmp"))


SWEEP_PLOTS = """
import json, sys
import matplotlib
matplotlib.use("svg")
from pathlib import Path
import numpy as np
from types import SimpleNamespace
from cdasys.systems.studies.sweep import Sweep, point_key, write_maps
from cdasys.systems.studies.calibrate import plot_traces
out = Path(sys.argv[1])
sw = Sweep(Path("s.yaml"), Path("m.yaml"), [("speed", "rpm", [1000.0, 2000.0]),
                                             ("bmep", "bar", [2.0, 3.0])])
(out / "points").mkdir(parents=True)
for i, pt in enumerate(sw.points()):
    row = {f"{m}.{k}": 0.1 * i + j for j, m in enumerate(("paper", "limit_aware"))
           for k in ("torque_deviation_reduction", "peak_to_peak_reduction",
                     "mhsg_average_power")}
    (out / "points" / f"{point_key(pt)}.json").write_text(json.dumps(
        {"ok": True, "row": row}))
maps = write_maps(sw, out)
th = np.linspace(-180, 180, 721)
p = 1e5 * (1 + 20 * np.exp(-(th / 30) ** 2))
pt = SimpleNamespace(name="p1", mode=4, theta=th, cycles=np.vstack([p, 1.01 * p]),
                     mean=p)
traces = plot_traces(SimpleNamespace(points=[pt]), {"lsq": [(th, p)]}, out)
print(matplotlib.get_backend(), len(maps), traces)
"""


def test_sweep_maps_and_calibration_traces_leave_the_backend_alone(tmp_path):
    """cdasys sweep and cdasys calibrate draw outside pyplot: a backend the user chose
    stays (they used to call matplotlib.use("Agg"))."""
    p = subprocess.run([sys.executable, "-c", SWEEP_PLOTS, str(tmp_path)],
                       capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "MPLBACKEND": ""})
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["svg", "3", "['traces.png']"], p.stdout
    assert (tmp_path / "map_mhsg_average_power.png").stat().st_size > 1000
    assert (tmp_path / "traces.png").stat().st_size > 1000


def test_study_controllers_in_parallel_give_the_sequential_results(tmp_path, capfd,
                                                                   caplog):
    """The controllers' runs on 2 processes: the same run folders (every signal of
    results.nc equal), the same indices and the same plots as one after the other;
    each line a worker prints is whole and names its controller."""
    import xarray as xr

    from cdasys.systems.studies.study import run_mhsg_study
    model = ROOT / "models/cda.yaml"
    ov = {"experiment.cycles": 1}
    seq = run_mhsg_study(model, tmp_path / "seq", ov, methods=["none", "paper"], jobs=1,
                         progress=False)
    capfd.readouterr()
    caplog.set_level("INFO", logger="cdasys")     # the workers log at the study's level
    par = run_mhsg_study(model, tmp_path / "par", ov, methods=["none", "paper"], jobs=2,
                         progress=True)
    err = capfd.readouterr().err
    assert par["controllers"] == seq["controllers"]
    assert par["plots"] == seq["plots"] and len(par["plots"]) == 5
    assert par["engine"] == seq["engine"]
    for m in ("none", "paper"):
        with xr.open_dataset(tmp_path / "seq" / m / "results.nc", engine="h5netcdf") as a, \
                xr.open_dataset(tmp_path / "par" / m / "results.nc",
                                engine="h5netcdf") as b:
            assert list(a.data_vars) == list(b.data_vars)
            for n in a.data_vars:
                np.testing.assert_array_equal(a[n].values, b[n].values, err_msg=n)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert any(ln.startswith("[paper] cdasys: integration:") for ln in lines), err
    assert any(ln.startswith("[none] cdasys: pipeline:") for ln in lines), err
    assert all(ln.startswith(("[none] ", "[paper] ")) for ln in lines
               if "integration:" in ln), err


KEY = """
import sys
import cdasys
m = cdasys.load(sys.argv[1])
print(m.simulator(compiled=False, progress=False).key)
"""


def test_the_model_and_its_library_key_are_the_same_in_every_process(tmp_path):
    """The compile pipeline gives the same model whatever the process's string hash
    seed (the matching of equations to unknowns used to iterate a set of strings):
    the controllers' processes of a study, or two runs, share the cached C library
    and give the same numbers. Seeds 1 and 3 gave two models of cda.yaml before."""
    keys = set()
    for seed in ("1", "3"):
        p = subprocess.run([sys.executable, "-c", KEY, str(ROOT / "models/cda.yaml")],
                           capture_output=True, text=True, cwd=ROOT,
                           env={**os.environ, "PYTHONHASHSEED": seed})
        assert p.returncode == 0, p.stderr
        keys.add(p.stdout.split()[-1])
    assert len(keys) == 1, keys


def test_concurrent_first_compiles_share_the_cache(tmp_path):
    """Two runs compiling the same model into an empty cache at once (the study's
    processes on a first run): both complete, one library each kind, no partial
    file (each is compiled in a temporary folder and renamed into place), and only one
    of them compiles (the other waits for its libraries)."""
    env = {**os.environ, "CDASYS_CACHE": str(tmp_path / "cache"), "MPLBACKEND": "Agg"}
    procs = [subprocess.Popen([sys.executable, "-m", "cdasys", "run", str(TWO),
                               "--compiled", "--out", str(tmp_path / f"r{k}")],
                              cwd=ROOT, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for k in range(2)]
    errs = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        errs.append(err)
    assert sum("C compile: the model's" in e for e in errs) == 1, errs
    libs = sorted(f.name for f in (tmp_path / "cache").iterdir()
                  if f.name != ".locks")          # the compilers' lock files
    assert len([n for n in libs if n.endswith(".so") and not n.startswith("out-")]) == 1
    assert len([n for n in libs if n.startswith("out-")]) == 1
    assert all(n.endswith(".so") for n in libs), libs     # no temporary folder left
    a, b = (open_result(tmp_path / f"r{k}") for k in range(2))
    for n in a.names():
        np.testing.assert_array_equal(a[n], b[n])


def test_ctrl_c_stops_a_parallel_study_and_the_runs_keep_what_they_computed(tmp_path):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) while the
    controllers integrate on 2 processes: exit 130, each run being integrated writes its
    folder with status interrupted, the run not started does not start."""
    proc = subprocess.Popen([sys.executable, "-m", "cdasys", "run",
                             str(ROOT / "models/cda.yaml"), "--jobs", "2",
                             "--out", str(tmp_path / "s")], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.stderr is not None
    seen, going = [], set()
    for line in proc.stderr:        # both controllers past their first cycle
        seen.append(line)
        m = re.match(r"\[(paper|limit_aware)\] integration: +\d+% ([0-9.]+)/", line)
        if m and float(m.group(2)) >= 1.5:
            going.add(m.group(1))
        if len(going) == 2:
            break
    assert len(going) == 2, seen
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    for m in ("paper", "limit_aware"):
        s = json.loads((tmp_path / "s" / m / "summary.json").read_text())
        assert s["status"] == "interrupted"
        assert open_result(tmp_path / "s" / m).angle[-1] > 4 * np.pi   # a cycle kept
    assert not (tmp_path / "s/none").exists()
    assert not (tmp_path / "s/summary.json").exists()
