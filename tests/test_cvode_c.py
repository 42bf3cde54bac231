"""CVODE in C (experiment.solver: cvode_c, solver/cvode_c.py): the same integration as
CasADi's CVODES, in one C call a segment. Where SUNDIALS is not installed the simulator
says so and integrates with CasADi's CVODES: each test checks the path it ran."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

import cdasys
from cdasys.solver.cvode_c import available

OSCILLATOR = """
components:
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}, start: {w: 100 rad/s}}
  sd: {type: SpringDamper, params: {c: 2000 N*m/rad, d: 1 N*m*s/rad}}
  J2: {type: Inertia, params: {J: 0.3 kg*m^2}, start: {w: -20 rad/s}}
connections:
  - [J1.flange_b, sd.flange_a]
  - [sd.flange_b, J2.flange_a]
experiment: {stop_time: 0.5 s, output_interval: 1 ms, rtol: 1e-10, atol: 1e-12,
             solver: cvode_c}
"""


def _path(sim, caplog) -> str:
    if available():
        assert sim.plugin == "cvode_c" and sim.cvode_c is not None
    else:
        assert sim.plugin == "cvodes" and "libsundials-dev" in caplog.text
    return sim.plugin


def test_free_two_inertias_against_the_analytic_solution(netlist, caplog):
    """Two inertias on a spring-damper, free: the twist q is a damped oscillator,
    q'' = -k q - b q' with k = c (1/J1 + 1/J2), b = d (1/J1 + 1/J2), q(0) = 0,
    q'(0) = w2 - w1; the angular momentum is exactly conserved."""
    caplog.set_level(logging.WARNING, logger="cdasys")
    sim = cdasys.load(netlist("osc.yaml", OSCILLATOR)).simulator(progress=False)
    _path(sim, caplog)
    r = sim.run()
    J1, J2, c, d = 0.15, 0.3, 2000.0, 1.0
    k, b = c * (1 / J1 + 1 / J2), d * (1 / J1 + 1 / J2)
    s, wd = b / 2, math.sqrt(k - (b / 2) ** 2)
    t = r.time
    q = (-20.0 - 100.0) / wd * np.exp(-s * t) * np.sin(wd * t)
    assert np.max(np.abs(r["sd.phi_rel"] - q)) < 1e-7 * np.max(np.abs(q))
    L = 0.15 * r["J1.w"] + 0.3 * r["J2.w"]
    assert np.max(np.abs(L - (0.15 * 100 - 0.3 * 20))) < 1e-9 * 9.0
    assert sim.solver_stats["nsteps"] > 100 and sim.solver_stats["nfevals"] > 100


def test_the_hil_model_runs_as_with_casadi(models, caplog):
    """The HIL model (crank domain, accounting integrals, the controller between
    segments) at rtol 1e-10: the brake and MHSG torques, the crank speed and the work
    accounts agree with CasADi's CVODES to within the tolerances."""
    caplog.set_level(logging.WARNING, logger="cdasys")
    ov = {"experiment.cycles": 4, "experiment.rtol": 1e-10, "experiment.atol": 1e-12,
          "experiment.outputs": ["brake.tau", "mhsg.tau_m", "crank.w", "brake.W",
                                 "friction.W_loss"]}
    runs = {}
    for solver in ("cvode_c", "cvodes"):
        sim = cdasys.load(models / "cda_fast.yaml", {**ov, "experiment.solver": solver}) \
            .simulator(progress=False)
        if solver == "cvode_c":
            _path(sim, caplog)
        runs[solver] = sim.run()
    a, b = runs["cvode_c"], runs["cvodes"]
    assert np.array_equal(a.angle, b.angle)
    for name in ("brake.tau", "mhsg.tau_m", "crank.w"):
        scale = np.max(np.abs(b[name]))
        assert np.max(np.abs(a[name] - b[name])) < 1e-6 * scale, name
    # the work accounts: integrals outside the Newton system and the error test (their
    # error follows the states' steps: at rtol 1e-8 both paths are within 3e-6 of the
    # converged brake work, on different sides)
    for name in ("brake.W", "friction.W_loss"):
        assert abs(a[name][-1]) > 10.0
        assert a[name][-1] == pytest.approx(b[name][-1], rel=1e-7), name


def test_the_c_loop_s_run_time_outputs_are_the_compiled_map_s(models, caplog):
    """On the C path the signals the blocks read (pressures, speed, the monitor's
    outputs) are computed in the integrator's loop from its state, the accounts' start
    values and the segment's time map: exactly what the compiled map gives from the
    stored states, at every point of every segment, in the crank domain and in time."""
    caplog.set_level(logging.WARNING, logger="cdasys")
    sim = cdasys.load(models / "cda_fast.yaml", {"experiment.cycles": 3}) \
        .simulator(progress=False)
    _path(sim, caplog)
    sim.run()
    _same_run_outputs(sim)


def test_the_c_loop_s_outputs_in_the_time_domain(netlist, caplog, pi_loop):
    """A discrete PI (time domain) on the C path: its inputs (a step in time, the
    speed) from the C loop's outputs, exactly the compiled map's, and the closed loop
    as with CasADi's CVODES."""
    caplog.set_level(logging.WARNING, logger="cdasys")
    f = netlist("pi.yaml", pi_loop.format(T=0.01, k=0.4, Ti=0.15, J=0.2, b=0.05, stop=0.4))
    ov = {"setpoint.start_time": "0.05 s", "experiment.output_interval": "2 ms"}
    sim = cdasys.load(f, {**ov, "experiment.solver": "cvode_c"}).simulator(progress=False)
    _path(sim, caplog)
    r = sim.run()
    _same_run_outputs(sim)
    ref = cdasys.load(f, {**ov, "experiment.solver": "cvodes"}).simulate(progress=False)
    assert abs(r["J.w"][-1]) > 10.0
    assert np.max(np.abs(r["J.w"] - ref["J.w"])) < 1e-7 * 100


def _same_run_outputs(sim) -> None:
    """Every stored segment's run-time outputs equal the compiled map's from its states
    (on CasADi's path, the fallback, they are the map's by construction)."""
    assert sim.run_names and len(sim._segs) > 3
    for g in sim._segs[1:]:
        ref = sim.out_run(g["x"][:len(sim.dae.x)], g["z"], sim._p_out, g["d"], g["t"])
        assert np.array_equal(g["run"], ref)


def test_without_sundials_it_says_so_and_runs_with_casadi(netlist, caplog, monkeypatch):
    """No SUNDIALS library: one warning that names the package, and the run integrated
    by CasADi's CVODES (the same result as asking for cvodes)."""
    import cdasys.solver.cvode_c as cc
    monkeypatch.setattr(cc, "available", lambda: False)
    caplog.set_level(logging.WARNING, logger="cdasys")
    f = netlist("osc.yaml", OSCILLATOR)
    sim = cdasys.load(f).simulator(progress=False)
    assert sim.plugin == "cvodes" and sim.cvode_c is None
    assert "libsundials-dev" in caplog.text and "CasADi's CVODES" in caplog.text
    r = sim.run()
    ref = cdasys.load(f, {"experiment.solver": "cvodes"}).simulate(progress=False)
    assert np.array_equal(r["sd.phi_rel"], ref["sd.phi_rel"])


def test_the_sparse_newton_matrix_gives_the_same_oscillator(netlist, caplog, monkeypatch):
    """Above DENSE_MAX states the Newton matrix is SUNDIALS's sparse KLU on the
    Jacobian's pattern (with its diagonal): forced here on the oscillator, the same
    analytic solution."""
    import cdasys.solver.cvode_c as cc
    monkeypatch.setattr(cc, "DENSE_MAX", 2)
    caplog.set_level(logging.WARNING, logger="cdasys")
    sim = cdasys.load(netlist("osc.yaml", OSCILLATOR)).simulator(progress=False)
    if _path(sim, caplog) == "cvode_c":
        assert sim.cvode_c.sparse
    r = sim.run()
    J1, J2, c, d = 0.15, 0.3, 2000.0, 1.0
    k, b = c * (1 / J1 + 1 / J2), d * (1 / J1 + 1 / J2)
    s, wd = b / 2, math.sqrt(k - (b / 2) ** 2)
    q = -120.0 / wd * np.exp(-s * r.time) * np.sin(wd * r.time)
    assert np.max(np.abs(r["sd.phi_rel"] - q)) < 1e-7 * np.max(np.abs(q))
