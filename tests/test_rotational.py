"""Rotational domain against analytic solutions and conservation laws."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import curve_fit

import cdasys


def test_two_inertia_frequency_and_damping(models):
    """Relative motion after a torque step is a damped oscillator with
    omega_n = sqrt(c (J1+J2)/(J1 J2)) and zeta = d/2 sqrt((J1+J2)/(c J1 J2))."""
    m = cdasys.load(models / "examples/two_inertias.yaml")
    r = m.simulate()
    J1, J2, c, d = 0.15, 0.3, 1000.0, 0.5
    wn = math.sqrt(c * (J1 + J2) / (J1 * J2))
    zeta = d / 2 * math.sqrt((J1 + J2) / (c * J1 * J2))
    t, q = r.time, r["spring.phi_rel"]
    sel = t > 0.1 + 1e-9
    tt = t[sel] - 0.1

    def model(t, q0, a, b, s, wd):
        return q0 + np.exp(-s * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))

    p0 = [q[sel][-1], -q[sel][-1], 0.0, zeta * wn, wn * math.sqrt(1 - zeta ** 2)]
    popt, _ = curve_fit(model, tt, q[sel], p0=p0, maxfev=20000)
    s, wd = popt[3], popt[4]
    wn_sim = math.sqrt(wd ** 2 + s ** 2)
    zeta_sim = s / wn_sim
    assert wn_sim == pytest.approx(wn, rel=1e-3)
    assert zeta_sim == pytest.approx(zeta, rel=1e-3)
    # the steady relative angle (flange_b - flange_a, J2 lags): the spring carries
    # J2/(J1+J2) of the torque
    assert popt[0] == pytest.approx(-10.0 * J2 / (J1 + J2) / c, rel=1e-3)


def test_free_two_inertias_conserve_momentum(netlist):
    f = netlist("free.yaml", """
components:
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}, start: {w: 100 rad/s}}
  sd: {type: SpringDamper, params: {c: 2000 N*m/rad, d: 1 N*m*s/rad}}
  J2: {type: Inertia, params: {J: 0.3 kg*m^2}, start: {w: -20 rad/s}}
connections:
  - [J1.flange_b, sd.flange_a]
  - [sd.flange_b, J2.flange_a]
experiment: {stop_time: 2 s, output_interval: 1 ms, rtol: 1e-10, atol: 1e-12}
""")
    r = cdasys.load(f).simulate()
    L = 0.15 * r["J1.w"] + 0.3 * r["J2.w"]
    L0 = 0.15 * 100 - 0.3 * 20
    assert np.max(np.abs(L - L0)) / abs(L0) < 1e-9
    # the damper dissipates: the two speeds meet at the common speed L0/(J1+J2)
    assert r["J1.w"][-1] == pytest.approx(L0 / 0.45, rel=1e-3)


def test_gear_train_ratio_exact_and_dynamics(models):
    r = cdasys.load(models / "examples/gear_train.yaml").simulate()
    w1, w2, w3 = r["w1.w"], r["J2.w"], r["w3.w"]
    sel = np.abs(w3) > 1e-6
    assert np.max(np.abs(w1[sel] / w3[sel] - 10.0)) < 1e-12
    assert np.max(np.abs(w1[sel] / w2[sel] - 4.0)) < 1e-12
    # against the reduced ODE: J_eq dw1/dt = tau - tau_load(w3)/10, w3 = w1/10
    J_eq = 0.01 + 0.05 / 16 + 0.4 / 100

    def rhs(t, y):
        w3_ = y[0] / 10
        return [(5.0 - 2.0 * w3_ * abs(w3_) / 100.0 / 10.0) / J_eq]

    ref = solve_ivp(rhs, (0, 5), [0.0], t_eval=r.time, rtol=1e-11, atol=1e-12)
    assert np.max(np.abs(ref.y[0] - w1)) < 1e-5 * np.max(np.abs(w1))


def test_rigidly_joined_inertias_index_reduction(netlist):
    """Two inertias joined directly and a prescribed exact speed: index reduction."""
    f = netlist("rigid.yaml", """
components:
  src: {type: ConstantTorque, params: {tau_constant: 3 N*m}}
  J1: {type: Inertia, params: {J: 0.1 kg*m^2}}
  J2: {type: Inertia, params: {J: 0.2 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
  - [J1.flange_b, J2.flange_a]
experiment: {stop_time: 1 s}
""")
    m = cdasys.load(f)
    r = m.simulate()
    assert len(m.compile().dae.x) == 2
    assert r["J2.a"][-1] == pytest.approx(3.0 / 0.3, rel=1e-12)
    assert r["J1.w"][-1] == pytest.approx(10.0, rel=1e-9)


def test_exact_speed_source_drives_inertia(netlist):
    f = netlist("speed.yaml", """
components:
  ref: {type: Ramp, params: {height: 100 rad/s, duration: 1 s}}
  drive: {type: Speed, params: {exact: true}}
  J: {type: Inertia, params: {J: 0.5 kg*m^2}}
  ts: {type: TorqueSensor}
  load: {type: Damper, params: {d: 0.1 N*m*s/rad}}
  ground: {type: Fixed}
connections:
  - [ref.y, drive.w_ref]
  - [drive.flange, ts.flange_a]
  - [ts.flange_b, J.flange_a]
  - [J.flange_b, load.flange_a]
  - [load.flange_b, ground.flange]
experiment: {stop_time: 2 s, output_interval: 10 ms}
""")
    r = cdasys.load(f).simulate()
    t = r.time
    w_ref = 100 * np.clip(t, 0, 1)
    assert np.max(np.abs(r["J.w"] - w_ref)) < 1e-6
    # torque to accelerate J and overcome the damper: J*100 + d*w during the ramp
    mid = (t > 0.2) & (t < 0.8)
    assert np.allclose(r["ts.tau"][mid], 0.5 * 100 + 0.1 * w_ref[mid], rtol=1e-6)
