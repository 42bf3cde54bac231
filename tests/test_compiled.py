"""The compiled path: same results as the CasADi virtual machine, cached by model hash."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import cdasys

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")


def test_compiled_equals_interpreted_and_is_cached(models, tmp_path, monkeypatch):
    monkeypatch.setenv("CDASYS_CACHE", str(tmp_path / "cache"))
    path = models / "examples/orifice_discharge.yaml"
    r0 = cdasys.load(path).simulate(stop_time="3 s")
    m1 = cdasys.load(path)
    s1 = m1.simulator(stop_time="3 s", compiled=True)
    assert s1.cached is False and s1.compile_time > 0
    r1 = s1.run()
    assert np.max(np.abs(r1["tank.p"] - r0["tank.p"])) < 1e-6 * 5e5
    # a second model from the same netlist with other parameter values: same library
    m2 = cdasys.load(path, {"tank.p_start": "4 bar"})
    s2 = m2.simulator(stop_time="3 s", compiled=True)
    assert s2.cached is True
    assert s2.compile_time < 0.5 * s1.compile_time
    r2 = s2.run()
    assert r2["tank.p"][0] == pytest.approx(4e5)
    libs = list((tmp_path / "cache").glob("*.so"))
    assert len(libs) == 2       # the model's library and its output library


@pytest.mark.parametrize("method", ["BDF", "LSODA"])
def test_scipy_peer_integrates_the_same_segments_as_cvodes(models, method):
    """The benchmark's peer (solver/peer.py): scipy's integrators on the simulator's own
    segment function and Jacobian give CVODES's trajectory within the tolerances."""
    from cdasys.solver.peer import ScipyPeer
    m = cdasys.load(models / "examples" / "two_inertias.yaml")
    a = m.simulator(compiled=False, progress=False).run()
    sim = m.simulator(compiled=False, progress=False)
    sim.peer = ScipyPeer(sim, method)
    b = sim.run()
    assert sim.peer.n_rhs > 10
    for n in ("J1.phi", "J1.w"):
        np.testing.assert_allclose(b[n], a[n], rtol=1e-4, atol=1e-5 * np.max(np.abs(a[n])))
