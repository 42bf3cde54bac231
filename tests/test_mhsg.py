"""The 48V MHSG and its in-cylinder-pressure-based controller (issue 5): the machine's
step response and limits against python-control, the phase-lead compensator, the torque
estimate against the model's torque sensor, and the paper's control results."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

import cdasys
from cdasys.components.mhsg.controller import lead_response, periodic_filter
from cdasys.components.mhsg.indices import peak_to_peak, torque_deviation

ct = pytest.importorskip("control")

W_CRANK = 1000 * 2 * math.pi / 60          # 1000 rpm
RATIO = 2.67
TAU = 3e-3                                   # the MHSG time constant (MHSG default)
T_D = 2e-3                                   # its dead time (ProfileSource delay)

STEP_BENCH = """
description: The MHSG on its pulley at a fixed crank speed; the set-point is a profile
  over crank angle (recorded from a step in cycle 1, replayed in cycle 2) read 2 ms late.
components:
  crank: {{type: ConstantSpeed, params: {{w_fixed: {w} rad/s}}}}
  angle: {{type: AngleSensor}}
  tach: {{type: SpeedSensor}}
  pulley: {{type: Pulley}}
  rotor: {{type: Inertia, params: {{J: 0.005 kg*m^2}}}}
  mhsg: {{type: MHSG}}
  battery: {{type: Battery}}
  ground: {{type: Ground}}
  step: {{type: Step, params: {{height: {h} N*m, start_time: {ts} s}}}}
  rec: {{type: CycleProfileRecorder, params: {{period: 720 deg, unit: N*m}}}}
  cmd: {{type: ProfileSource, params: {{delay: {td} s, unit: N*m}}}}
connections:
  - [crank.flange, angle.flange, tach.flange, pulley.flange_crank]
  - [pulley.flange_mhsg, rotor.flange_a]
  - [rotor.flange_b, mhsg.flange]
  - [mhsg.p, battery.p]
  - [mhsg.n, battery.n, ground.p]
  - [step.y, rec.u]
  - [rec.profile, cmd.table]
  - [angle.phi, cmd.angle]
  - [tach.w, cmd.w]
  - [cmd.y, mhsg.tau_ref]
experiment: {{domain: crank, crank: crank.phi, cycles: 2, output_angle: 0.05 deg,
             rtol: 1e-9, atol: 1e-10}}
"""


@pytest.mark.parametrize("height", [20.0, 80.0])
def test_step_response_against_python_control(netlist, height):
    """Cycle 2 replays the step recorded in cycle 1 (in cycle 1 the table is still
    empty): the set-point steps to `height` at 720 deg (cycle 1's table read 2 ms late
    gives its end), falls to 0 at 720 deg + 2 ms and steps up again near 1080 deg + 2 ms.
    Reference: python-control's first-order lag 1/(tau s + 1) driven by the exactly
    delayed set-point, clipped at the limit min(100 N m, 10 kW / w_m) (80 N m exceeds the
    35.8 N m the power allows)."""
    w = W_CRANK
    cycle_t = 4 * math.pi / w
    ts = math.radians(360.25) / w          # the step in cycle 1, between two table angles
    r = cdasys.load(netlist("step.yaml", STEP_BENCH.format(w=w, h=height, ts=ts, td=T_D))
                    ).simulate(progress=False)
    t, tau_m = r.time, r["mhsg.tau_m"]
    w_m = RATIO * w
    lim = min(100.0, 10e3 / w_m)
    # the limits hold at every output instant
    assert np.all(np.abs(tau_m) <= lim * (1 + 1e-9))
    assert np.all(np.abs(tau_m * r["mhsg.w"]) <= 10e3 * (1 + 1e-9))
    # (the model's |w| is smoothed over 1 rad/s: sqrt(w^2 + 1), 6e-6 relative here)
    assert np.allclose(r["mhsg.T_lim"], lim, rtol=1e-5)
    lim = float(r["mhsg.T_lim"][0])
    # the reference over cycle 2: set-point (delayed exactly), clipped, through the lag
    sel = t >= cycle_t
    tk = t[sel]
    x0 = float(r["mhsg.x"][sel][0])
    sys = ct.ss(ct.tf([1.0], [TAU, 1.0]))
    # the set-point the table defines: cycle 1's step sampled every 0.5 deg, linear
    # between values, wrapping at 720 deg, read T_d late (exact: constant speed); a
    # uniform 1 us grid for python-control (its input is linear between points)
    grid = np.radians(np.arange(1441) * 0.5)
    table = np.where(grid / w >= ts, height, 0.0)
    table[-1] = table[0]
    fine = np.linspace(tk[0], tk[-1], int(round((tk[-1] - tk[0]) / 1e-6)) + 1)
    uf = np.interp((w * (fine - T_D)) % (4 * math.pi), grid, table)
    uf = np.clip(uf, -lim, lim)
    ref = ct.forced_response(sys, fine, uf, X0=x0 / sys.C[0, 0]).outputs
    ref = np.interp(tk, fine, ref)
    err = np.max(np.abs(tau_m[sel] - ref))
    assert err < 0.01 * min(height, lim), f"max error {err:.4g} N m"
    # and the response does reach the (clipped) set-point and fall back to 0
    assert tau_m[sel].max() > 0.99 * min(height, lim)
    assert tau_m[sel].min() < 0.01 * min(height, lim)


def test_lead_compensator_against_python_control():
    """Eq. 15, T_c(s) = K_c (tau s + 1)/(omega tau s + 1): our frequency response and the
    periodic steady state of our harmonic filter against python-control."""
    Kc, tau, omega = 1.3, 3e-3, 0.1
    w = np.logspace(0, 5, 200)
    ref = ct.tf([Kc * tau, Kc], [omega * tau, 1.0])(1j * w)
    ours = lead_response(Kc, tau, omega, w)
    assert np.max(np.abs(ours - ref) / np.abs(ref)) < 1e-6
    # the periodic filter: a harmonic comes out with the gain and phase of T_c there
    period, n = 0.12, 1440
    t = np.arange(n) * period / n
    for k in (1, 4, 17):
        wk = 2 * math.pi * k / period
        y = periodic_filter(np.sin(wk * t), period, lambda s: lead_response(Kc, tau, omega, s))
        g = ct.tf([Kc * tau, Kc], [omega * tau, 1.0])(1j * wk)
        assert np.max(np.abs(y - abs(g) * np.sin(wk * t + np.angle(g)))) < 1e-6 * abs(g)


def test_torque_indices_on_known_traces():
    """TD = RMS of T(theta) - T(theta - 180 deg): zero for a trace with a 180 deg period,
    analytic for one with a 360 deg period."""
    th = np.arange(0, 720, 0.5)
    even = 50 * np.sin(np.radians(4 * th))          # 180 deg period
    assert torque_deviation(even) < 1e-12
    odd = 30 * np.sin(np.radians(th))               # 360 deg period: T - T(-180) = 2 T
    assert torque_deviation(odd) == pytest.approx(2 * 30 / math.sqrt(2), rel=1e-9)
    assert peak_to_peak(odd) == pytest.approx(60, rel=1e-6)


# -- the main job: `cdasys run models/cda.yaml` -----------------------------------------

def _ctrl(s: dict, method: str) -> dict:
    return {k: v["value"] for k, v in s["controllers"][method].items()}


def test_main_job_prints_the_table_and_writes_the_study(cda_study):
    s, out, stdout = cda_study
    for line in ("TD red.", "none", "paper", "limit_aware"):
        assert line in stdout
    for m in ("paper", "limit_aware"):
        c = _ctrl(s, m)
        for k in ("torque_deviation_reduction", "peak_to_peak_reduction",
                  "mhsg_average_power", "torque_deviation", "peak_to_peak"):
            assert k in c and math.isfinite(c[k])
    for f in ("cylinder_pressures.png", "torque_components.png", "mhsg_torque.png",
              "torque_with_without_mhsg.png", "summary.json"):
        assert (out / f).stat().st_size > 1000
    for m in ("none", "paper", "limit_aware"):
        assert json.loads((out / m / "summary.json").read_text())["engine"]["converged"]


def test_estimate_against_the_torque_sensor(cda_study):
    """Eqs. 9-13 from the cylinder pressures against the model's brake torque sensor over
    the last cycle: RMS error below 5 % of the cycle's peak-to-peak torque."""
    s, _, _ = cda_study
    c = _ctrl(s, "paper")
    assert c["estimate_error_vs_pp"] < 0.05


def test_1000_rpm_paper_controller(cda_study):
    """1000 rpm, 2 bar, CDA: the MHSG works inside its limits, draws 2-5 kW on average
    (the paper: 3.54 kW) and reduces the torque deviation and peak-to-peak torque."""
    s, _, _ = cda_study
    c = _ctrl(s, "paper")
    assert c["mhsg_within_limits"]
    assert 2 <= c["mhsg_average_power"] <= 5      # kW
    assert c["torque_deviation_reduction"] > 0.5
    assert c["peak_to_peak_reduction"] > 0.1
    print(f"1000 rpm paper: TD {c['torque_deviation_reduction']:.1%}, "
          f"PP {c['peak_to_peak_reduction']:.1%}, {c['mhsg_average_power']:.2f} kW")


@pytest.mark.xfail(strict=True, reason=(
    "issue 5 acceptance 4 is not met: our engine's CDA torque pulse needs about 15 kW of "
    "MHSG power at its peak at 1000 rpm (10 kW allows 35.8 N m at the MHSG shaft, the "
    "desired profile peaks at about 55 N m); the reduction reached is ~60 %"))
def test_1000_rpm_reduction_reaches_95_percent(cda_study):
    s, _, _ = cda_study
    assert _ctrl(s, "paper")["torque_deviation_reduction"] >= 0.95


def test_3000_rpm_limit_aware_beats_the_paper(tmp_path, cli):
    """At 3000 rpm the 10 kW rating allows 11.9 N m: the paper's clipped profile loses
    much of its effect, the limit-aware profile gets clearly more within the same limits."""
    out = tmp_path / "study3000"
    p = cli("run", "models/cda.yaml", "--set", "speed=3000 rpm", "--out", str(out),
            "--no-progress")
    assert p.returncode == 0, p.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    pa, la = _ctrl(s, "paper"), _ctrl(s, "limit_aware")
    assert pa["mhsg_within_limits"] and la["mhsg_within_limits"]
    assert la["torque_deviation_reduction"] > 1.3 * pa["torque_deviation_reduction"]
    assert la["torque_deviation_reduction"] > pa["torque_deviation_reduction"] + 0.04
    print(f"3000 rpm: paper TD {pa['torque_deviation_reduction']:.1%} "
          f"({pa['mhsg_average_power']:.2f} kW), limit-aware "
          f"{la['torque_deviation_reduction']:.1%} ({la['mhsg_average_power']:.2f} kW)")


def test_the_limits_are_what_holds_the_1000_rpm_result_back(tmp_path, cli):
    """With the 10 kW rating lifted (torque still +-100 N m), the same controllers cancel
    the deviation: the limit-aware profile to at least 95 %, the paper's (whose lead
    leaves a residual lag omega tau = 0.3 ms) to more than 85 %. So the shortfall of the
    default run is the power rating, not the estimate or the compensation."""
    out = tmp_path / "unlimited"
    p = cli("run", "models/cda.yaml", "--set", "mhsg.P_max=1000 kW",
            "--set", "mhsg_ctrl.P_max=1000 kW", "--out", str(out), "--no-progress")
    assert p.returncode == 0, p.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    pa, la = _ctrl(s, "paper"), _ctrl(s, "limit_aware")
    assert la["torque_deviation_reduction"] >= 0.95
    assert pa["torque_deviation_reduction"] > 0.85
    assert la["mhsg_peak_torque"] <= 100.0
    print(f"unlimited power: paper {pa['torque_deviation_reduction']:.1%}, limit-aware "
          f"{la['torque_deviation_reduction']:.1%}, peak {la['mhsg_peak_torque']:.1f} N m, "
          f"{la['mhsg_average_power']:.2f} kW")


MOTORING = """
description: The MHSG motoring at a constant torque and speed from the 48V battery.
components:
  shaft: {{type: ConstantSpeed, params: {{w_fixed: {w} rad/s}}}}
  mhsg: {{type: MHSG}}
  battery: {{type: Battery, params: {{SOC_start: 0.6}}}}
  ground: {{type: Ground}}
  cmd: {{type: Constant, params: {{k: {T} N*m, unit: N*m}}}}
connections:
  - [shaft.flange, mhsg.flange]
  - [mhsg.p, battery.p]
  - [mhsg.n, battery.n, ground.p]
  - [cmd.y, mhsg.tau_ref]
experiment: {{stop_time: 20 s, output_interval: 10 ms, rtol: 1e-9, atol: 1e-10}}
"""


@pytest.mark.parametrize("T", [20.0, -30.0])
def test_electric_power_and_battery(netlist, T):
    """Motoring and generating: the electric power is the shaft power over (or times)
    the efficiency of the map (reference: scipy's RegularGridInterpolator on the same
    table); the battery's charge balance dSOC/dt = -i/Q and terminal voltage
    v = OCV(SOC) - R_i i hold; the energy the battery delivers equals the electric
    power drawn over the run (the DC link stores next to nothing)."""
    from scipy.interpolate import RegularGridInterpolator

    from cdasys.components.electrical.basic import Battery
    from cdasys.components.mhsg.machine import MHSG
    w = 300.0
    r = cdasys.load(netlist("m.yaml", MOTORING.format(w=w, T=T))).simulate(progress=False)
    d = {k: v.default for k, v in MHSG.declarations.items() if hasattr(v, "default")}
    eta_map = RegularGridInterpolator((d["eta_speeds"], d["eta_torques"]),
                                      np.reshape(d["eta_table"], (4, 4)))
    sel = r.time > 0.05                      # after the 3 ms response
    tau_m = r["mhsg.tau_m"][sel]
    assert np.allclose(tau_m, T, rtol=1e-6)
    P = T * w
    eta = float(eta_map([[w, abs(T)]])[0])
    P_el = P / eta if P > 0 else P * eta
    assert np.allclose(r["mhsg.P_el"][sel], P_el, rtol=1e-5)
    b = {k: v.default for k, v in Battery.declarations.items() if hasattr(v, "default")}
    soc, i, v, t = r["battery.SOC"], r["battery.i"], r["battery.v"], r.time
    ocv = np.interp(soc, b["SOC_grid"], b["OCV_table"])
    assert np.allclose(v, ocv - b["R_i"] * i, rtol=1e-9, atol=1e-9)
    Q = b["Q"] * 3600.0
    k0 = int(np.argmax(sel))                 # from the end of the response on
    ii, tt = i[k0:], t[k0:]
    charge = cumulative_trapezoid(ii, tt, initial=0.0)
    assert np.allclose(soc[k0:], soc[k0] - charge / Q, atol=1e-8)
    E_batt = np.trapezoid(v * i, t)
    E_el = np.trapezoid(r["mhsg.P_el"], t)
    assert E_batt == pytest.approx(E_el, rel=1e-4)
    assert (soc[-1] < 0.6) == (T > 0)
