"""The cdasys command as a user types it."""

from __future__ import annotations

import json

import numpy as np


def test_run_writes_the_run_folder_and_never_overwrites(cli, models, tmp_path):
    out = tmp_path / "runs" / "ti"
    p = cli("run", str(models / "examples/two_inertias.yaml"), "--out", str(out),
            "--set", "J2.J=0.5 kg*m^2", "--set", "experiment.stop_time=0.5 s")
    assert p.returncode == 0, p.stderr
    assert "real-time factor" in p.stdout
    for f in ["results.nc", "summary.json", "speeds.png"]:
        assert (out / f).exists(), f
    s = json.loads((out / "summary.json").read_text())
    assert s["counts"]["states"] == 4
    assert s["simulated_time"] == {"value": 0.5, "unit": "s"}
    from cdasys import open_result
    r = open_result(out)
    assert np.allclose(r.time[-1], 0.5) and r.unit("J1.w") == "rad/s"
    # the default folder is new for every run
    p1 = cli("run", str(models / "examples/two_inertias.yaml"), "--set",
             "experiment.stop_time=0.1 s", cwd=tmp_path)
    p2 = cli("run", str(models / "examples/two_inertias.yaml"), "--set",
             "experiment.stop_time=0.1 s", cwd=tmp_path)
    assert p1.returncode == p2.returncode == 0
    assert (tmp_path / "runs/two_inertias").is_dir()
    assert (tmp_path / "runs/two_inertias-2").is_dir()


def test_check_prints_counts(cli, models):
    p = cli("check", str(models / "examples/gear_train.yaml"), "--verbose")
    assert p.returncode == 0, p.stderr
    assert "states" in p.stdout and "reduce_index" in p.stdout


def test_components_lists_the_library(cli):
    p = cli("components")
    assert p.returncode == 0
    for name in ["Inertia", "SpringDamper", "Volume", "Orifice", "DiscretePI"]:
        assert name in p.stdout
    p = cli("components", "Inertia")
    assert "J [kg*m^2]" in p.stdout and "flange_a" in p.stdout


def test_graph_writes_a_picture(cli, models, tmp_path):
    out = tmp_path / "g.png"
    p = cli("graph", str(models / "examples/shaft_line.yaml"), "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert out.stat().st_size > 10_000


def test_help_is_there(cli):
    p = cli("--help")
    assert p.returncode == 0 and "examples:" in p.stdout and "run" in p.stdout
    p = cli("run", "--help")
    assert "--set" in p.stdout
