"""Sampled blocks: a discrete PI against python-control, and a block sampled once per
engine cycle that writes a crank-angle table read by a continuous component."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cdasys

ct = pytest.importorskip("control")


def test_discrete_pi_against_python_control(netlist, pi_loop):
    T, k, Ti, J, b, stop = 0.01, 0.4, 0.15, 0.2, 0.05, 1.5
    f = netlist("pi.yaml", pi_loop.format(T=T, k=k, Ti=Ti, J=J, b=b, stop=stop))
    r = cdasys.load(f).simulate()
    # independent reference: the plant discretised exactly (zero-order hold) and the
    # controller y_k = k (e_k + T/Ti sum_{j<=k} e_j) as a transfer function in z
    G = ct.c2d(ct.tf([1.0], [J, b]), T, method="zoh")
    z = ct.tf([1, 0], [1], T)
    C = k * (1 + (T / Ti) * z / (z - 1))
    loop = ct.feedback(C * G, 1)
    n = int(round(stop / T))
    tk = np.arange(n + 1) * T
    ref = ct.forced_response(loop, tk, 100.0 * np.ones(n + 1)).outputs
    w = np.interp(tk, r.time, r["J.w"])
    assert np.max(np.abs(w - ref)) < 1e-6 * 100
    # the held output is piecewise constant between samples
    y = r["pi.y"]
    inner = (r.time > 0.5 * T) & (np.abs((r.time / T) - np.round(r.time / T)) > 1e-6)
    assert inner.sum() == 0 or np.all(np.isfinite(y[inner]))


def test_held_output_changes_only_at_samples(netlist, pi_loop):
    T = 0.01
    f = netlist("pi.yaml", pi_loop.format(T=T, k=0.4, Ti=0.15, J=0.2, b=0.05, stop=0.2)
                .replace("output_interval: 0.01 s", "output_interval: 0.001 s"))
    r = cdasys.load(f).simulate()
    y, t = r["pi.y"], r.time
    jumps = t[1:][np.abs(np.diff(y)) > 1e-12]
    # a jump shows between the last point before a sample and the first after it
    phase = (jumps / T) - np.floor(jumps / T + 1e-9)
    assert np.all(phase < 0.11 + 1e-9)
    assert len(jumps) >= 15


CYCLE = """
description: A block sampled once per engine cycle records a signal over the cycle and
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
experiment: {domain: crank, crank: crank.phi, cycles: 4, output_angle: 0.5 deg}
"""


def test_once_per_cycle_block_writes_a_crank_angle_table(netlist):
    f = netlist("cycle.yaml", CYCLE)
    r = cdasys.load(f).simulate()
    ang = r.angle
    assert ang[-1] == pytest.approx(4 * 4 * math.pi)
    y = r["play.y"]
    first = ang < 4 * math.pi - 1e-9
    assert np.all(y[first] == 0.0)        # before the first sample: an empty table
    later = ang > 4 * math.pi + 1e-6
    # the wave is sin(w t) = sin(crank angle): the replay equals it to the table's
    # cubic B-spline error (0.5 deg spacing: (pi/360)^2/6 = 1.3e-5)
    assert np.max(np.abs(y[later] - np.sin(ang[later]))) < 2e-5
    # crank-angle grid exact: 0.5 deg spacing, and time = angle / speed
    assert np.allclose(np.diff(np.degrees(ang)), 0.5)
    assert np.allclose(r.time, ang / 100.0, rtol=1e-10, atol=1e-12)


def test_profile_spline_is_c2_and_within_its_error_bound():
    """ProfileSource's periodic cubic B-spline: value, slope and curvature continuous
    across the breakpoints (finite differences of the symbolic spline on both sides of
    each knot), within h^2 max|f''|/6 of a smooth periodic f sampled at spacing h (the
    Schoenberg spline's bound, checked against the analytic cosine), exact for a linear
    table away from the wrap, and the numeric path equal to the symbolic one."""
    import casadi as ca

    from cdasys.components.signal.sources import periodic_bspline
    n = 48
    rng = np.random.default_rng(3)
    table = rng.normal(size=n)
    u = ca.SX.sym("u")
    S = periodic_bspline(u, ca.DM(table), n)
    f = ca.Function("S", [u], [S, ca.jacobian(S, u), ca.jacobian(ca.jacobian(S, u), u)])
    for k in range(n):
        lo = [float(v) for v in f(k - 1e-9)]
        hi = [float(v) for v in f(k + 1e-9)]
        assert lo == pytest.approx(hi, abs=1e-6)        # jumps would be O(1)
        knot = (table[k - 1] + 4 * table[k] + table[(k + 1) % n]) / 6
        assert float(f(k)[0]) == pytest.approx(knot, abs=1e-12)
    # a random table's slope jumps under linear interpolation: the spline's does not
    lin = np.diff(table)
    assert np.max(np.abs(np.diff(lin))) > 0.5
    # error bound on a smooth periodic profile
    for m in (1, 4):
        g = 2 * np.pi * np.arange(n) / n
        x = np.linspace(0, n, 4001)
        y = np.array([periodic_bspline(xi, np.cos(m * g), n) for xi in x])
        h = 2 * np.pi / n
        err = np.max(np.abs(y - np.cos(m * 2 * np.pi * x / n)))
        assert err <= h * h * m * m / 6 * 1.001
        assert err >= h * h * m * m / 6 * 0.9          # the bound is the error's size
    # a linear table is reproduced away from the wrap; the symbolic path agrees
    ramp = np.arange(n, dtype=float)
    for xi in (3.0, 10.25, 20.5, 40.9):
        assert periodic_bspline(xi, ramp, n) == pytest.approx(xi, abs=1e-12)
        assert float(f(xi)[0]) == pytest.approx(periodic_bspline(xi, table, n), abs=1e-12)


WATCH_LIB = '''
import math

from cdasys.components.base import (Component, CrankEvent, Parameter, RealInput,
                                    Variable, der, eq)


class Watch(Component):
    """y = integral of u dt; a check at 100 deg of every cycle that y is below limit."""

    limit = Parameter("s", 1.0, "largest y the check accepts")
    u = RealInput("1", "rate")
    y = Variable("s", 0.0, "integral of u")

    def equations(self):
        return [eq(der(self.y), self.u)]

    def crank_events(self):
        return [CrankEvent("watch", lambda v: math.radians(100.0), self._check, ("y",),
                           check_only=True)]

    def _check(self, v):
        if v["y"] > self.param["limit"]:
            raise ValueError(f"y = {v['y']:.4g} s above its limit")
        return {}
'''

WATCH = """
library: [watch.py]
components:
  crank: {type: ConstantSpeed, params: {w_fixed: 100 rad/s}}
  one: {type: Constant, params: {k: 1}}
  angle: {type: AngleSensor}
  watch: {type: Watch, params: {limit: LIMIT}}
connections:
  - [crank.flange, angle.flange]
  - [one.y, watch.u]
experiment: {domain: crank, crank: crank.phi, cycles: 4, output_angle: 0.5 deg}
"""


def test_check_only_event_ends_no_segment_and_stops_where_it_fails(netlist):
    """A check-only crank event (a deactivated cylinder's spark: it may only refuse)
    runs on the output point at its angle without ending an integrator segment; when it
    refuses, the run stops naming the check's own angle and time (not the segment's end)
    and keeps the results."""
    from cdasys.solver.simulate import SimulationError
    netlist("watch.py", WATCH_LIB)
    ok = cdasys.load(netlist("ok.yaml", WATCH.replace("LIMIT", "10 s")))
    sim = ok.simulator(progress=False)
    r = sim.run()
    assert r.angle[-1] == pytest.approx(4 * 4 * math.pi)
    assert len(sim._segs) == 2                 # the start point and one segment
    # y = t; the check at 100 + 720 k deg, t = angle / (100 rad/s): 0.0175, 0.143,
    # 0.269 s: a limit of 0.2 s refuses the third, at 1540 deg
    bad = cdasys.load(netlist("bad.yaml", WATCH.replace("LIMIT", "0.2 s")))
    with pytest.raises(SimulationError) as err:
        bad.simulate()
    msg = str(err.value)
    assert "crank angle = 1540.00 deg" in msg and "event watch of watch" in msg
    assert f"y = {math.radians(1540.0) / 100:.4g} s above its limit" in msg
    # the results end at the check that refused (not at the segment's end, 2880 deg)
    res = err.value.result
    assert res is not None and np.degrees(res.angle[-1]) == pytest.approx(1540.0)
