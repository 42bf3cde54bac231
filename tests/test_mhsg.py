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
    for line in ("TD red.", "none", "paper", "limit_aware", "energy account of the last "
                 "cycle", "mass account of cda_loop", "energy closure (of the fuel energy)"):
        assert line in stdout
    # every controller's run closes its energy account (the first law, issue 11)
    assert set(s["accounts"]) == {"none", "paper", "limit_aware"}
    for a in s["accounts"].values():
        assert abs(a["energy_closure"]) < 1e-4 and a["loop_species_closure"] < 1e-9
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


def test_the_controllers_against_the_bound(cda_study):
    """1000 rpm, 2 bar: what is known about the paper's 98 % (issue 16). The bound of any
    MHSG torque within +-100 N m / +-10 kW (components/mhsg/bound.py, computed on the
    engine torque without MHSG) is below 95 %: the general target exceeds the limit on
    more than 5 % of the cycle, so no controller reaches the paper's figure on this
    engine at this point. No controller beats the zero-lag bound (beyond the 3 % by which
    the engine's own torque changes once the MHSG smooths its speed); the limit-aware
    one gets within 5 points of the bound through the MHSG's 3 ms lag, which is what
    keeps it from the zero-lag bound; the paper's controller stays below it."""
    s, _, _ = cda_study
    b = {k: v["value"] for k, v in s["bound"].items()}
    pa, la = _ctrl(s, "paper"), _ctrl(s, "limit_aware")
    assert b["target_beyond_limit_share"] > 0.05
    assert b["torque_deviation_reduction"] < 0.95
    for c in (pa, la):
        assert c["torque_deviation_reduction"] <= b["torque_deviation_reduction"] + 0.03
        assert c["gap_to_bound"] == pytest.approx(
            b["torque_deviation_reduction"] - c["torque_deviation_reduction"], abs=1e-12)
    lag = b["lag_torque_deviation_reduction"]
    assert lag < b["torque_deviation_reduction"]
    assert abs(la["torque_deviation_reduction"] - lag) < 0.05
    assert pa["torque_deviation_reduction"] < la["torque_deviation_reduction"]
    assert 0 < la["bound_gap_closed"] < 1
    assert b["peak_to_peak_reduction"] <= b["peak_to_peak_bound_reduction"] + 1e-9
    print(f"1000 rpm bound: TD {b['torque_deviation_reduction']:.1%} (lag {lag:.1%}), "
          f"limits bind on {b['target_beyond_limit_share']:.1%}; limit-aware closes "
          f"{la['bound_gap_closed']:.0%} of the paper's gap")


def test_the_fuel_figures_of_the_study(cda_study):
    """BSFC with the MHSG's net electric energy charged (at the study's generation
    efficiency, 0.8): the same as the engine's without MHSG torque; higher with a
    controller, by the electric energy drawn per cycle / 0.8 against the brake work."""
    s, _, _ = cda_study
    none = _ctrl(s, "none")
    assert none["BSFC_charged"] == pytest.approx(none["BSFC"], rel=1e-12)
    for m in ("paper", "limit_aware"):
        c = _ctrl(s, m)
        e = s["engine"][m]
        W_b = 4 * math.pi * e["brake_torque"]["value"]
        E = c["net_electric_energy"] * 1e3
        assert E > 0                           # the machine's losses, from the battery
        assert c["BSFC_charged"] == pytest.approx(c["BSFC"] * W_b / (W_b - E / 0.8),
                                                  rel=1e-9)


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


# -- the controllers' maths on their own (fast): the limit-aware QP against IPOPT, the
# -- general firing-interval target and torque deviation index ---------------------------

def _crank_torque(n_cyl: int, deactivated: tuple[int, ...], N: int = 1440, *,
                  p_loop: float = 0.74e5, burn: tuple[float, ...] | None = None
                  ) -> np.ndarray:
    """A realistic engine torque over one cycle of an engine with n_cyl evenly spaced
    cylinders (firing TDC of cylinder i at i 720/n_cyl deg), some deactivated: the
    slider-crank torque of polytropic compression and expansion with a Wiebe burn in the
    firing cylinders (gas exchange at 0.5 / 1.05 bar), closed gas springs at `p_loop` in
    the deactivated ones (compressed at both TDCs), minus a constant friction torque.
    `burn` scales each firing cylinder's pressure rise (cycle-to-cycle spread)."""
    from cdasys.components.mhsg.controller import slider_crank_torque
    B, S, l, cr = 0.072, 0.097, 0.1522, 10.0
    r, A = S / 2, math.pi * B * B / 4
    Vd = A * S
    Vc = Vd / (cr - 1)
    theta = np.arange(N) * 4 * math.pi / N
    T = np.full(N, -8.0)
    for i in range(n_cyl):
        ph = (theta - i * 4 * math.pi / n_cyl + 2 * math.pi) % (4 * math.pi) - 2 * math.pi
        V = Vc + A * (r * (1 - np.cos(ph)) + l - np.sqrt(l * l - (r * np.sin(ph)) ** 2))
        Vb = Vc + Vd
        if i in deactivated:
            p = p_loop * (Vb / V) ** 1.3
        else:
            d = np.degrees(ph)
            xb = np.where(d > -10, 1 - np.exp(-5 * np.clip((d + 10) / 45, 0, None) ** 3), 0)
            rise = 6.0 * (burn[i] if burn else 1.0)
            p = np.where(np.abs(ph) < math.pi, 0.5e5 * (Vb / V) ** 1.33 * (1 + rise * xb),
                         np.where(ph >= math.pi, 1.05e5, 0.5e5))
        T += slider_crank_torque(p, ph, B, S, l, 1e5)
    return T


def _ipopt_limit_aware(Tc: np.ndarray, Lc: np.ndarray, a: float, r: float, weight: float,
                       n_cyl: int) -> np.ndarray:
    """The independent reference: the QP as it was first written (set-point u and MHSG
    response y on the grid, the periodic ZOH-exact lag as equalities, the shift by the
    firing interval written out), solved by IPOPT to 1e-12 with its bounds not relaxed."""
    import casadi as ca
    nc = len(Tc)
    k = nc // n_cyl
    u, y, Tp = ca.SX.sym("u", nc), ca.SX.sym("y", nc), ca.SX.sym("T", nc)
    tot = Tp + r * y
    shift = ca.vertcat(tot[nc - k:], tot[:nc - k])               # T(theta - Delta)
    J = ca.sumsqr(tot - shift) + weight * ca.sumsqr(r * y)
    g = ca.vertcat(y[1:], y[0]) - (a * y + (1 - a) * u)
    S = ca.nlpsol("ref", "ipopt", {"x": ca.vertcat(u, y), "p": Tp, "f": J, "g": g},
                  {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                   "ipopt.tol": 1e-12, "ipopt.bound_relax_factor": 0.0})
    big = 1e6 * np.ones(nc)
    sol = S(x0=np.zeros(2 * nc), p=Tc, lbg=0, ubg=0, lbx=np.concatenate([-Lc, -big]),
            ubx=np.concatenate([Lc, big]))
    assert S.stats()["success"], S.stats()["return_status"]
    return np.array(sol["x"]).ravel()[:nc]


def _objective_by_recursion(u: np.ndarray, Tc: np.ndarray, a: float, r: float,
                            weight: float, n_cyl: int) -> float:
    """J(u) with the lag as its periodic recursion y[i+1] = a y[i] + (1 - a) u[i],
    solved as a dense linear system, and the shift as a roll: no FFT, no structure."""
    n = len(u)
    E = np.roll(np.eye(n), 1, axis=1) - a * np.eye(n)        # (E y)_i = y[i+1] - a y[i]
    y = np.linalg.solve(E, (1 - a) * u)
    tot = Tc + r * y
    d = tot - np.roll(tot, n // n_cyl)
    return float(d @ d + weight * (r * y) @ (r * y))


def _qp_cases() -> list[tuple[str, int, np.ndarray, np.ndarray, float]]:
    """(name, n_cyl, T on the 2 deg grid, L, a): realistic CDA traces at 1000 and 3000 rpm
    (power-limited MHSG, tau = 3 ms), an i3 and an i6, and random smooth traces with
    random limits and lags."""
    cases = []
    for rpm, n_cyl, deac in ((1000, 4, (0, 2)), (3000, 4, (0, 2)), (1000, 3, (1,)),
                             (2000, 6, (0, 2, 4))):
        w = rpm * 2 * math.pi / 60
        T = _crank_torque(n_cyl, deac).reshape(-1, 4).mean(axis=1)
        th = np.arange(360) * 4 * math.pi / 360
        wm = RATIO * w * (1 + 0.01 * np.sin(n_cyl / 2 * th))
        L = np.minimum(100.0, 10e3 / wm)
        a = math.exp(-(4 * math.pi / w) / 360 / TAU)
        cases.append((f"{n_cyl}cyl-{rpm}rpm", n_cyl, T, L, a))
    rng = np.random.default_rng(12)
    for j, n_cyl in enumerate((4, 4, 3, 6, 2)):
        h = np.arange(1, 61)
        th = np.arange(360) * 2 * math.pi / 360
        amp = rng.normal(size=60) * 80 / h
        T = (amp[:, None] * np.cos(h[:, None] * th + rng.uniform(0, 6.3, 60)[:, None])
             ).sum(axis=0)
        L = rng.uniform(5, 40) * (1 + 0.5 * np.sin(th + rng.uniform(0, 6.3)) ** 2)
        cases.append((f"random{j}-{n_cyl}cyl", n_cyl, T, L, rng.uniform(0.8, 0.97)))
    return cases


QP_CASES = _qp_cases()


@pytest.mark.parametrize("case", QP_CASES, ids=[c[0] for c in QP_CASES])
def test_limit_aware_qp_against_ipopt(case):
    """The structured solver (banded PDAS/interior point in the MHSG response) finds the
    optimum of the QP that IPOPT finds on the original (u, y) formulation: objective
    within 1e-6 relative (both evaluated by the dense recursion, not by the solver), not
    worse than IPOPT's beyond round-off, the set-point within 1e-6 of the largest limit
    (the directions IPOPT leaves least determined are the firing orders, weighted only by
    the small `weight`), and the limits hold exactly in floating point."""
    from cdasys.components.mhsg.limit_aware import LimitAwareQP
    name, n_cyl, T, L, a = case
    u, info = LimitAwareQP(len(T), n_cyl).solve(T, L, a, RATIO, 1e-4)
    assert info["converged"]
    ref = _ipopt_limit_aware(T, L, a, RATIO, 1e-4, n_cyl)
    J = _objective_by_recursion(u, T, a, RATIO, 1e-4, n_cyl)
    J_ref = _objective_by_recursion(ref, T, a, RATIO, 1e-4, n_cyl)
    assert abs(J - J_ref) <= 1e-6 * abs(J_ref)
    assert J <= J_ref * (1 + 1e-12)
    assert info["objective"] == pytest.approx(J, rel=1e-9)
    assert np.max(np.abs(u - ref)) <= 1e-6 * np.max(L)
    assert np.all(np.abs(u) <= L)
    # the limits are what the optimum runs into: a real test of the constraints
    assert np.any(info["status"] != 0)


def test_limit_aware_qp_warm_start_and_fallback_give_the_same_optimum():
    """The same optimum (to round-off) from a cold start (interior point, then PDAS), a
    warm start with the optimal sets (one PDAS step), a warm start with the sets of
    another trace, and the BVLS fallback (PDAS given no steps): the answer does not
    depend on the path, only the work does."""
    from cdasys.components.mhsg.limit_aware import LimitAwareQP
    _, n_cyl, T, L, a = QP_CASES[0]
    qp = LimitAwareQP(len(T), n_cyl)
    u0, i0 = qp.solve(T, L, a, RATIO, 1e-4)
    assert i0["method"] == "ipm+pdas"
    u1, i1 = qp.solve(T, L, a, RATIO, 1e-4, status=i0["status"])
    assert i1["method"] == "pdas" and i1["iterations"] == {"pdas": 1, "ipm": 0}
    other = qp.solve(QP_CASES[1][2], QP_CASES[1][3], a, RATIO, 1e-4)[1]["status"]
    u2, i2 = qp.solve(T, L, a, RATIO, 1e-4, status=other)
    u3, i3 = LimitAwareQP(len(T), n_cyl, max_iter=0).solve(T, L, a, RATIO, 1e-4)
    assert i3["method"] == "bvls"
    for u in (u1, u2, u3):
        assert np.max(np.abs(u - u0)) <= 1e-7 * np.max(L)
        assert np.all(np.abs(u) <= L)
    assert np.array_equal(i1["status"], i0["status"])
    assert i3["objective"] == pytest.approx(i0["objective"], rel=1e-9)


def test_limit_aware_qp_without_limits_is_the_general_target():
    """With limits out of reach the QP's MHSG torque at the crank, r y, cancels all but the
    firing orders of the engine torque (the general target) up to the small weight: the
    deviation left is below 1e-3 of the engine's (w = 1e-4 against |d_h|^2 >= 1 for
    n_cyl = 6)."""
    from cdasys.components.mhsg.indices import firing_mean
    from cdasys.components.mhsg.limit_aware import LimitAwareQP, lag_response
    for n_cyl, deac in ((3, (1,)), (4, (0, 2)), (6, (0, 2, 4))):
        T = _crank_torque(n_cyl, deac).reshape(-1, 4).mean(axis=1)
        a = 0.9
        u, info = LimitAwareQP(len(T), n_cyl).solve(T, np.full(len(T), 1e4), a, RATIO, 1e-4)
        assert np.all(info["status"] == 0)
        ry = RATIO * lag_response(u, a)
        target = firing_mean(T, n_cyl) - T
        assert np.sqrt(np.mean((ry - target) ** 2)) < 1e-3 * np.sqrt(np.mean(target ** 2))


def test_limit_aware_method_of_the_block():
    """`MHSGController.limit_aware` on the 0.5 deg grid: the QP on the 2 deg block means
    (block minima of the limits), linear between the 2 deg values, within the fine-grid
    limits; its second call is warm-started from the first's sets (one PDAS step)."""
    from cdasys.components.mhsg.controller import MHSGController
    from cdasys.components.mhsg.limit_aware import LimitAwareQP
    c = MHSGController("ctrl", {"method": "limit_aware", "period": 4 * math.pi,
                                "period_unit": "rad"})
    c.check_parameters()
    c.reset()
    T = _crank_torque(4, (0, 2))
    w = W_CRANK * (1 + 0.01 * np.sin(2 * np.arange(1440) * 4 * math.pi / 1440))
    L = c.limits(w)
    period = 4 * math.pi / W_CRANK
    u = c.limit_aware(T, L, period)
    assert np.all(np.abs(u) <= L)
    a = math.exp(-period / 360 / TAU)
    uc, _ = LimitAwareQP(360, 4).solve(T.reshape(-1, 4).mean(axis=1),
                                       L.reshape(-1, 4).min(axis=1), a, RATIO, 1e-4)
    ref = np.clip(np.interp(np.arange(1440), np.arange(360) * 4 + 1.5, uc, period=1440),
                  -L, L)
    assert np.max(np.abs(u - ref)) <= 1e-7 * np.max(L)
    assert c.state["qp"]["method"] == "ipm+pdas"
    c.limit_aware(T, L, period)
    assert c.state["qp"]["iterations"] == {"pdas": 1, "ipm": 0}
    # the block (with its solver and warm start) pickles, for a study run in processes
    import pickle
    c2 = pickle.loads(pickle.dumps(c))
    assert np.array_equal(c2.limit_aware(T, L, period), u)


def test_general_target_is_eq14_on_a_360_deg_periodic_trace():
    """For the four-cylinder, on a trace that repeats every 360 deg (the paper's CDA mode:
    two cylinders 360 deg apart fire alike, the other two are alike gas springs), the
    mean over the four 180 deg shifts is (T + T(-180)) / 2, so the general target is
    Eq. 14 to round-off; with a 720 deg order in the trace (one firing cylinder burning
    faster) they differ."""
    from cdasys.components.mhsg.controller import MHSGController
    c = MHSGController("ctrl", {"period": 4 * math.pi, "period_unit": "rad"})
    rng = np.random.default_rng(3)
    half = rng.normal(size=720).cumsum()
    for T in (np.tile(half, 2), np.tile(_crank_torque(4, (0, 2))[:720], 2)):
        g, p = c.general_target(T), c.paper_target(T)
        assert np.max(np.abs(g - p)) <= 1e-12 * np.max(np.abs(p))
    # the synthetic CDA trace is 360 deg periodic by construction, to round-off
    T = _crank_torque(4, (0, 2))
    assert np.max(np.abs(c.general_target(T) - c.paper_target(T))) < 1e-9 * np.ptp(T)
    T = _crank_torque(4, (0, 2), burn=(1, 1.2, 1, 0.8))
    assert np.max(np.abs(c.general_target(T) - c.paper_target(T))) > 0.01 * \
        np.max(np.abs(c.paper_target(T)))


@pytest.mark.parametrize("n_cyl,deac", [(3, (1,)), (4, (0, 2)), (6, (0, 2, 4)),
                                        (6, (1,)), (5, (0, 3))])
def test_ideal_profile_cancels_the_torque_deviation(n_cyl, deac):
    """The general target applied without limits and lag (engine torque + ratio x target)
    leaves a torque deviation (shift by 720 / n_cyl deg) below 1e-9 of the engine's own,
    for an inline 3 with a cylinder off, the four-cylinder in CDA, an inline 6 with a bank
    of three off, one with a single cylinder off, and a five-cylinder; also with a burn
    that differs from cylinder to cylinder."""
    from cdasys.components.mhsg.controller import MHSGController
    from cdasys.components.mhsg.indices import torque_deviation
    tdc = [i * 4 * math.pi / n_cyl for i in range(n_cyl)]
    c = MHSGController("ctrl", {"method": "general", "n_cyl": n_cyl, "theta_tdc": tdc,
                                "period": 4 * math.pi, "period_unit": "rad"})
    c.check_parameters()
    burn = tuple(1 + 0.1 * np.sin(np.arange(n_cyl)))
    for T in (_crank_torque(n_cyl, deac), _crank_torque(n_cyl, deac, burn=burn)):
        td0 = torque_deviation(T, n_cyl)
        assert td0 > 1.0                                     # N m: a real deviation
        total = T + RATIO * c.desired(T)
        assert torque_deviation(total, n_cyl) <= 1e-9 * td0


def test_torque_deviation_index_generalised():
    """TD_n = RMS[T(theta) - T(theta - 720 deg / n)]: for n = 4 exactly (bit for bit) the
    definition of the physics notes, RMS[T(theta) - T(theta - 180 deg)]; for a harmonic
    h of amplitude A, sqrt(2) A |sin(pi h / n)| (zero for the firing orders), also for
    n = 7, whose interval is not a whole number of 0.5 deg samples (band-limited shift)."""
    from cdasys.components.mhsg.indices import firing_mean, firing_shift, torque_deviation
    th = np.arange(1440) * 4 * math.pi / 1440
    rng = np.random.default_rng(5)
    T = rng.normal(size=1440).cumsum()
    old = float(np.sqrt(np.mean((T - np.roll(T, 360)) ** 2)))
    assert torque_deviation(T) == old and torque_deviation(T, 4) == old
    for n in (3, 4, 6, 7):
        for h in (1, 2, 3, 6, 7):
            A = 10.0
            x = A * np.cos(h * th / 2 + 0.3)                # h per 720 deg cycle
            ref = math.sqrt(2) * A * abs(math.sin(math.pi * h / n))
            assert torque_deviation(x, n) == pytest.approx(ref, abs=1e-9 * A)
            # the mean over the shifts keeps the firing orders only
            keep = x if h % n == 0 else 0 * x
            assert np.max(np.abs(firing_mean(x, n) - keep)) < 1e-9 * A
    x = np.cos(3 * th / 2)
    assert np.max(np.abs(firing_shift(x, 7) - np.cos(3 * (th - 4 * math.pi / 7) / 2))) < 1e-9


def test_controller_checks_its_engine_data():
    """One TDC per cylinder; Eq. 14 only for the four-cylinder; the limit-aware grid a
    multiple of the cylinder count; the pressures given must be n_cyl."""
    from cdasys.components.base import ComponentError
    from cdasys.components.mhsg.controller import MHSGController
    base = {"period": 4 * math.pi, "period_unit": "rad"}
    with pytest.raises(ComponentError, match="theta_tdc has 4 angles for n_cyl = 3"):
        MHSGController("c", {**base, "n_cyl": 3}).check_parameters()
    tdc3 = [0.0, 4 * math.pi / 3, 8 * math.pi / 3]
    with pytest.raises(ComponentError, match="method paper is Eq. 14 of the four-cyl"):
        MHSGController("c", {**base, "n_cyl": 3, "theta_tdc": tdc3,
                             "method": "paper"}).check_parameters()
    tdc7 = [i * 4 * math.pi / 7 for i in range(7)]
    with pytest.raises(ComponentError, match="not a multiple of n_cyl = 7"):
        MHSGController("c", {**base, "n_cyl": 7, "theta_tdc": tdc7,
                             "method": "limit_aware"}).check_parameters()
    MHSGController("c", {**base, "n_cyl": 7, "theta_tdc": tdc7,
                         "method": "general"}).check_parameters()
    with pytest.raises(ComponentError, match="positive weight"):
        MHSGController("c", {**base, "method": "limit_aware",
                             "weight": 0.0}).check_parameters()


@pytest.mark.parametrize("method", ["general", "limit_aware"])
def test_block_update_for_an_inline_three(method):
    """The sampled block's update for a three-cylinder engine (pressures of three
    cylinders over one cycle at constant speed): the estimate uses the three TDCs, the
    desired profile is the general target of the estimate (general) or within the limits
    (limit-aware), and the profile holds n values."""
    from cdasys.components.mhsg.controller import MHSGController, slider_crank_torque
    tdc = [0.0, 4 * math.pi / 3, 8 * math.pi / 3]
    c = MHSGController("c", {"method": method, "n_cyl": 3, "theta_tdc": tdc,
                             "period": 4 * math.pi, "period_unit": "rad"})
    c.check_parameters()
    c.reset()
    ang = np.linspace(0, 4 * math.pi, 2881)
    p = []
    for i in range(3):
        ph = (ang - tdc[i] + 2 * math.pi) % (4 * math.pi) - 2 * math.pi
        fire = 1.0 if i != 1 else 0.0
        p.append(1e5 + (20e5 * fire + 5e5) * np.exp(-(np.degrees(ph) - 10) ** 2 / 400))
    buffers = {"angle": ang, "t": ang / W_CRANK, "p": np.array(p),
               "w": np.full(len(ang), W_CRANK)}
    out = c.update(ang[-1] / W_CRANK, {}, buffers)
    assert out["profile"].shape == (1440,)
    est = c.state["estimate"]
    grid = est["angle"]
    ind = sum(slider_crank_torque(np.interp(grid, ang, p[i]), grid - tdc[i], 0.072, 0.097,
                                  0.1522, 1e5) for i in range(3))
    assert np.allclose(est["indicated"], ind, rtol=1e-12, atol=1e-9)
    if method == "general":
        assert np.allclose(c.state["desired"], c.general_target(est["engine"]), atol=1e-12)
    else:
        assert np.all(np.abs(c.state["desired"]) <= c.limits(buffers["w"][:1440]) + 1e-12)
        assert c.state["qp"]["converged"]
    with pytest.raises(ValueError, match="2 cylinder pressures for n_cyl = 3"):
        c.update(0.0, {}, {**buffers, "p": np.array(p[:2])})


SIZED_P = """
description: An MHSG controller of an n-cylinder engine fed n pressures at constant speed.
components:
  crank: {{type: ConstantSpeed, params: {{w_fixed: 104.72 rad/s}}}}
  rotor: {{type: Inertia, params: {{J: 0.1 kg*m^2}}}}
  tach: {{type: SpeedSensor}}
{sources}
  ctrl: {{type: MHSGController, params: {{period: 720 deg, resolution: 0.5 deg,
         method: general, n_cyl: {n}, theta_tdc: {tdc}}}}}
connections:
  - [crank.flange, rotor.flange_a, tach.flange]
  - [tach.w, ctrl.w]
{conns}
experiment: {{domain: crank, crank: crank.phi, cycles: 2, output_angle: 0.5 deg}}
"""


def _sized_netlist(n: int, connected: int) -> str:
    tdc = "[" + ", ".join(f"{720 * i / n:g} deg" for i in range(n)) + "]"
    src = "\n".join(f"  p{i}: {{type: Constant, params: {{k: {1 + i} bar, unit: Pa}}}}"
                    for i in range(1, connected + 1))
    con = "\n".join(f"  - [p{i}.y, ctrl.p.{i}]" for i in range(1, connected + 1))
    return SIZED_P.format(sources=src, n=n, tdc=tdc, conns=con)


@pytest.mark.parametrize("n", [3, 6])
def test_pressure_input_sized_by_the_cylinder_count(netlist, n):
    """`MHSGController.p` has n_cyl elements: an i3 or i6 netlist connects 3 or 6
    pressures (and the block sees them all), one pressure too many or too few is a netlist
    error naming the port."""
    m = cdasys.load(netlist(f"i{n}.yaml", _sized_netlist(n, n)))
    r = m.simulate(progress=False)
    est = m.components["ctrl"].state["estimate"]
    assert est["indicated"].shape == (1440,)
    # the pressures of cylinder i = 1 + i bar, all seen: the indicated torque of n
    # constant pressures
    from cdasys.components.mhsg.controller import slider_crank_torque
    ref = sum(slider_crank_torque(np.full(1440, (2 + i) * 1e5), est["angle"] - 4 * math.pi *
                                  i / n, 0.072, 0.097, 0.1522, 1e5) for i in range(n))
    assert np.allclose(est["indicated"], ref, rtol=1e-9, atol=1e-9)
    assert r.time[-1] > 0
    with pytest.raises(Exception, match=rf"ctrl.p\[{n + 1}\] is connected but ctrl.p has {n}"):
        cdasys.load(netlist("more.yaml", _sized_netlist(n, n + 1))).compile()
    with pytest.raises(Exception, match=rf"ctrl.p\[{n}\].*not connected"):
        cdasys.load(netlist("less.yaml", _sized_netlist(n, n - 1))).compile()
