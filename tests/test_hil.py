"""The HIL-class variant: PressureTraceCylinder against the slider-crank virtual work,
the trace extraction against an analytic trace, and models/cda_fast.yaml replaying the
traces it was built from."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cdasys
from cdasys.components.engine import geometry as geo
from cdasys.systems.studies.hil_traces import cycle_traces

TRACE = """
engine: {cylinders: 1, tdc: [90 deg], mode: all}
components:
  crank: {type: ConstantSpeed, params: {w_fixed: 150 rad/s}}
  cyl1: {type: PressureTraceCylinder, params: {theta_tdc: 90 deg, m_rec: M_REC,
         p_trace: "[30, 12, 4, 1.5, 1, 1, 1.2, 8] bar"}}
connections:
  - [crank.flange, cyl1.flange]
experiment: {domain: crank, crank: crank.phi, cycles: 2, output_angle: 0.5 deg}
"""


@pytest.mark.parametrize("m_rec", [0.0, 0.35])
def test_trace_cylinder_torque_is_the_virtual_work_of_its_pressure(netlist, m_rec):
    """p is the periodic cubic B-spline of the trace from the firing TDC (at the knots
    (T[k-1] + 4 T[k] + T[k+1]) / 6); the crank torque is (p - p_cc) A_p s'(theta) minus
    the reciprocating inertia's m_rec omega^2 s' s'' (slider-crank kinematics, Heywood
    1988 Eq. 2.3), so over a cycle at constant speed its work is the integral of
    (p - p_cc) dV."""
    r = cdasys.load(netlist("trace.yaml", TRACE.replace("M_REC", f"{m_rec} kg"))).simulate(
        progress=False)
    B, S, l, CR = 0.072, 0.097, 0.1522, 12.0
    th = r.angle - math.radians(90.0)
    T = np.array([30, 12, 4, 1.5, 1, 1, 1.2, 8]) * 1e5
    loc = np.degrees(np.mod(th, 4 * math.pi))
    for k in range(8):
        j = np.flatnonzero(np.isclose(loc, 90.0 * k))
        assert len(j) and r["cyl1.p"][j[0]] == pytest.approx(
            (T[k - 1] + 4 * T[k] + T[(k + 1) % 8]) / 6, rel=1e-9)
    s1 = geo.piston_velocity_factor(th, S, l)
    s2 = geo.piston_acceleration_factor(th, S, l)
    tau = (r["cyl1.p"] - 1e5) * geo.piston_area(B) * s1 - m_rec * 150.0 ** 2 * s1 * s2
    assert np.max(np.abs(r["cyl1.tau"] - tau)) < 1e-9 * np.max(np.abs(tau))
    # the last cycle's work: integral tau dtheta = integral (p - p_cc) dV (the
    # reciprocating inertia's torque integrates to zero over a cycle)
    last = r.angle >= r.angle[-1] - 4 * math.pi - 1e-9
    a = r.angle[last]
    V = geo.volume(th[last], B, S, l, CR)
    W_tau = np.trapezoid(r["cyl1.tau"][last], a)
    W_pv = np.trapezoid(r["cyl1.p"][last] - 1e5, V)
    assert W_tau == pytest.approx(W_pv, rel=2e-4)


def test_cycle_traces_are_the_last_cycle_from_each_firing_tdc():
    """A run whose cylinders' pressures are known functions of their local angle: the
    traces are those functions on the grid k 720 deg / n (to the output points' linear
    interpolation), whatever the run's start and the cylinders' TDCs."""
    ang = np.radians(np.arange(37.0, 37.0 + 3 * 720.0 + 1e-9, 0.25))
    f = lambda loc: 1e5 * (2.0 + np.cos(loc / 2.0) + 0.3 * np.sin(3.0 * loc))  # noqa: E731
    tdc = {"cyl1": 0.0, "cyl2": math.radians(540.0), "cyl3": math.pi}
    p = {c: f(ang - t) for c, t in tdc.items()}
    tr = cycle_traces(ang, p, tdc, 180)
    loc = np.arange(180) * 4 * math.pi / 180
    for c in tdc:
        assert np.max(np.abs(tr[c] - f(loc))) < 1e-4 * 1e5
    with pytest.raises(ValueError, match="shorter than one cycle"):
        cycle_traces(ang[:100], p, tdc)


def test_fast_variant_replays_its_traces(models):
    """models/cda_fast.yaml: each cylinder's pressure is the trace file's at its firing
    TDC (the cubic B-spline's knot value), the friction's displacement is the trace
    cylinders' (the engine: section's injection counts them), and the paper's controller
    commands a set-point after its first cycle."""
    import yaml
    m = cdasys.load(models / "cda_fast.yaml", {"experiment.cycles": 3})
    r = m.simulate(progress=False)
    doc = yaml.safe_load((models / "lib/hil_traces_1000rpm.yaml").read_text())
    V_d = 4 * float(geo.displacement(0.072, 0.097))
    assert float(m.components["friction"].param["V_d"]) == pytest.approx(V_d, rel=1e-9)
    for c in ("cyl1", "cyl2", "cyl3", "cyl4"):
        T = np.array([float(v) for v in doc["components"][c]["params"]["p_trace"]
                      .split("]")[0].strip("[").split(",")]) * 1e5
        tdc = float(m.components[c].param["theta_tdc"])
        loc = np.degrees(np.mod(r.angle - tdc, 4 * math.pi))
        j = np.flatnonzero(np.isclose(loc, 0.0) | np.isclose(loc, 720.0))
        assert len(j)
        assert r[f"{c}.p"][j[-1]] == pytest.approx((T[-1] + 4 * T[0] + T[1]) / 6, rel=1e-9)
    late = r.angle > r.angle[0] + 4 * math.pi + 1e-6
    assert np.max(np.abs(r["mhsg.tau_ref"][late])) > 1.0


def test_mhsg_study_runs_on_the_hil_model(models, tmp_path):
    """`cdasys run models/cda_fast.yaml` is the MHSG study (models/lib/hil_base.yaml):
    the study stores the signals its indices read although the HIL's outputs do not ask
    for them all (mhsg.w; before, the study stopped with an internal error), and the
    paper's controller more than halves the torque deviation, with no MHSG power in the
    run without it."""
    from cdasys.solver.store import open_result
    from cdasys.systems.studies.study import run_mhsg_study
    s = run_mhsg_study(models / "cda_fast.yaml", tmp_path, {"experiment.cycles": 8},
                       jobs=1, progress=False)
    c = s["controllers"]
    assert c["paper"]["torque_deviation"]["value"] < 0.5 * c["none"]["torque_deviation"]["value"]
    assert abs(c["none"]["mhsg_average_power"]["value"]) < 1e-9
    assert s["operating_point"]["speed"]["value"] == pytest.approx(1000.0, rel=0.01)
    assert "mhsg.w" in open_result(tmp_path / "paper" / "results.nc")
    # every plot of the study drawn (the desired torque on the controller's 360-value
    # grid, the trace cylinders' pressures)
    assert not s.get("plot_errors") and len(s["plots"]) >= 4
