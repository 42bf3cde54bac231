"""Engine components against analytic solutions, conservation laws and published
constants: slider-crank, closed cylinder, flame speed, flame multipliers, valve flow."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cdasys
from cdasys.components.engine import flame
from cdasys.components.engine import geometry as geo
from cdasys.components.engine.analysis import Geometry, analyze_cycle
from cdasys.components.engine.cylinder import Cylinder
from cdasys.components.fluid.media import medium
from cdasys.components.fluid.thermo import AFR_STOICH, lower_heating_value
from cdasys.testing import Bench, isentropic_mass_flow

B, S, L, CR = 0.072, 0.097, 0.1522, 12.0

CLOSED = """
components:
  crank: {{type: ConstantSpeed, params: {{w_fixed: {rpm} rpm}}, start: {{phi: -180 deg}}}}
  cyl: {{type: Cylinder, params: {{phi_start: -180 deg, {params}}}}}
  capi: {{type: Cap}}
  cape: {{type: Cap}}
  spark: {{type: Constant, params: {{k: {spark} deg}}}}
connections:
  - [crank.flange, cyl.flange]
  - [cyl.intake, capi.port]
  - [cyl.exhaust, cape.port]
  - [spark.y, cyl.spark_advance]
experiment: {{domain: crank, crank: crank.phi, stop_angle: {stop} deg, output_angle: 0.5 deg,
             rtol: 1e-9, atol: 1e-11}}
"""


def closed_cylinder(netlist, params: str, spark: float = 20.0, stop: float = 540.0,
                    rpm: float = 1000.0, name: str = "closed.yaml", overrides=None):
    f = netlist(name, CLOSED.format(params=params, spark=spark, stop=stop, rpm=rpm))
    return cdasys.load(f, overrides).simulate(progress=False)


def test_piston_position_against_the_exact_formula():
    th = np.radians(np.linspace(-360, 360, 1441))
    r = S / 2
    # Heywood (1988) Eq. 2.4: s = a cos(theta) + sqrt(l^2 - a^2 sin^2(theta)), distance
    # from the crank axis; the distance from TDC is (a + l) - s
    s_axis = r * np.cos(th) + np.sqrt(L ** 2 - r ** 2 * np.sin(th) ** 2)
    assert np.max(np.abs(geo.piston_position(th, S, L) - ((r + L) - s_axis))) < 1e-15
    V = geo.volume(th, B, S, L, CR)
    Vd = math.pi / 4 * B ** 2 * S
    assert V.min() == pytest.approx(Vd / (CR - 1), rel=1e-12)
    assert V.max() == pytest.approx(Vd * CR / (CR - 1), rel=1e-12)
    # dV/dtheta against a central difference of V
    h = 1e-6
    fd = (geo.volume(th + h, B, S, L, CR) - geo.volume(th - h, B, S, L, CR)) / (2 * h)
    assert np.max(np.abs(geo.dvolume(th, B, S, L) - fd)) < 1e-9 * Vd


def test_motored_adiabatic_cylinder_is_isentropic(netlist):
    r = closed_cylinder(netlist, "medium: air_const, heat_transfer: false, p_start: 1 bar, "
                        "T_start: 300 K, Xi_start: [0, 0]", spark=0.0, stop=540.0)
    gamma = 1004.5 / (1004.5 - 287.05)
    pv = r["cyl.p"] * r["cyl.V"] ** gamma
    assert np.max(np.abs(pv / pv[0] - 1)) < 1e-3
    assert r["cyl.p"].max() == pytest.approx(1e5 * CR ** gamma, rel=1e-3)
    assert np.max(np.abs(r["cyl.m"] / r["cyl.m"][0] - 1)) < 1e-9


def _zone_energy(r, j):
    med = medium("engine_gas")
    ma, mf, mb, Mb, Tu, Tb = (r[f"cyl.{k}"][j] for k in ["m_a", "m_f", "m_bg", "M_b", "T_u",
                                                       "T_b"])
    m = ma + mf + mb
    mu = m - Mb
    fu = min(max(mf / (max(mu, 0) + 1e-12), 0.0), 0.25)
    bu = (mb - (1 + AFR_STOICH) * fu * Mb) / m
    Xu = np.array([fu, bu])
    Xp = np.array([0.0, bu + (1 + AFR_STOICH) * fu])
    return max(mu, 0) * float(med.u(Tu, Xu)) + Mb * float(med.u(Tb, Xp))


def test_first_law_closes_with_combustion_and_heat_transfer(netlist):
    """Closed cylinder, premixed stoichiometric charge, real properties, Woschni heat
    transfer, combustion: U(end) - U(start) = -W + Q to 1e-6 of the fuel energy."""
    r = closed_cylinder(netlist, "p_start: 0.5 bar, T_start: 350 K, "
                        "Xi_start: [0.0585, 0.06]", spark=20.0, stop=170.0)
    n = len(r.time)
    E_fuel = r["cyl.m_f"][0] * lower_heating_value()
    W = r["cyl.W"] - r["cyl.W"][0]
    Q = r["cyl.Q_w"] - r["cyl.Q_w"][0]
    U0 = _zone_energy(r, 0)
    for j in range(0, n, 20):
        closure = _zone_energy(r, j) - U0 + W[j] - Q[j]
        assert abs(closure) < 1e-6 * E_fuel, (np.degrees(r.angle[j]), closure / E_fuel)
    # it burned (before the zones merged): 99 % of what the flame can reach, eta_comb m
    assert r["cyl.x_b"].max() > 0.99 * Cylinder.eta_comb.default
    assert Q[-1] < 0                          # the gas lost heat to the walls
    assert np.max(np.abs(r["cyl.m"] / r["cyl.m"][0] - 1)) < 1e-9


DISS = "p_start: 0.5 bar, T_start: 350 K, Xi_start: [0.0585, 0.06]"


def test_first_law_closes_with_dissociation(netlist):
    """The burned zone at chemical equilibrium (dissociation: true): the charge's energy
    U (the model's account, with the equilibrium enthalpy read at the frozen gas law's
    pressure) changes by exactly -W + Q, to 1e-6 of the fuel energy (5e-9 measured at
    default settings, 2026-12-20; 7.7e-5 before the equations differentiated the table
    along that pressure)."""
    r = closed_cylinder(netlist, DISS + ", dissociation: true", spark=20.0, stop=170.0,
                        name="diss.yaml")
    E_fuel = r["cyl.m_f"][0] * lower_heating_value()
    W = r["cyl.W"] - r["cyl.W"][0]
    Q = r["cyl.Q_w"] - r["cyl.Q_w"][0]
    assert np.max(np.abs(r["cyl.U"] - r["cyl.U"][0] + W - Q)) < 1e-6 * E_fuel


def test_dissociation_cools_the_burned_gas(netlist):
    """Dissociation stores energy at the peak: the burned gas is cooler than frozen
    products. Reference: Cantera's equilibrium at constant internal energy and volume
    (gri30) of the frozen products at the frozen run's peak burned-gas temperature and
    its pressure there; the two-zone burn's history is not a single UV state, so the
    model's cooling is held to 0.7-1.4 of it."""
    ct = pytest.importorskip("cantera")
    diss = closed_cylinder(netlist, DISS + ", dissociation: true", spark=20.0, stop=170.0,
                           name="diss.yaml")
    frozen = closed_cylinder(netlist, DISS, spark=20.0, stop=170.0, name="frozen.yaml")
    i = int(np.argmax(frozen["cyl.T_b"]))
    T_f = float(frozen["cyl.T_b"][i])
    g = ct.Solution("gri30.yaml")
    g.TPX = T_f, float(frozen["cyl.p"][i]), {"CO2": 8, "H2O": 9, "N2": 12.5 * 0.79 / 0.21}
    g.equilibrate("UV")
    cooler = T_f - float(diss["cyl.T_b"].max())
    assert 0.7 < cooler / (T_f - g.T) < 1.4, (T_f, cooler, T_f - g.T)


def test_torque_is_virtual_work_and_mean_torque_is_imep(netlist):
    r = closed_cylinder(netlist, "p_start: 0.5 bar, T_start: 350 K, m_rec: 0 kg, "
                        "Xi_start: [0.0585, 0.06]", spark=15.0, stop=540.0)
    th = r.angle - 0.0
    p = r["cyl.p"]
    r_c = S / 2
    alpha = np.arcsin(r_c / L * np.sin(th))
    A = math.pi / 4 * B ** 2
    # paper Eq. 9 with the rod angle: P S R (sin theta + cos theta tan alpha)
    tau_ref = (p - 1e5) * A * r_c * (np.sin(th) + np.cos(th) * np.tan(alpha))
    assert np.max(np.abs(r["cyl.tau"] - tau_ref)) < 1e-9 * np.max(np.abs(tau_ref))
    # mean torque over the cycle -180..540 deg equals IMEP_net V_d / (4 pi)
    sel = (np.degrees(th) >= -180 - 1e-9)
    mean_tau = np.trapezoid(r["cyl.tau"][sel] + 1e5 * A * (
        r_c * (np.sin(th[sel]) + np.cos(th[sel]) * np.tan(alpha[sel]))), th[sel]) / (4 * math.pi)
    geom = Geometry(B, S, L, CR)
    imep = analyze_cycle(np.degrees(th[sel]), p[sel], geom)["IMEP_net"]
    assert mean_tau == pytest.approx(imep * geom.Vd / (4 * math.pi), rel=1e-4)


def metghalchi_keck(phi, T, p):
    """Metghalchi and Keck (1982), iso-octane: written out here as published."""
    Bm, Bphi, phim = 0.2632, -0.8472, 1.13
    a = 2.18 - 0.8 * (phi - 1)
    b = -0.16 + 0.22 * (phi - 1)
    return (Bm + Bphi * (phi - phim) ** 2) * (T / 298.0) ** a * (p / 101325.0) ** b


@pytest.mark.parametrize("phi, T, p", [(1.0, 298.0, 101325.0), (0.8, 500.0, 5e5),
                                       (1.2, 700.0, 2e6), (1.13, 400.0, 1e6)])
def test_laminar_flame_speed_is_metghalchi_keck(phi, T, p):
    assert float(flame.laminar_speed_undiluted(phi, T, p)) == pytest.approx(
        metghalchi_keck(phi, T, p), rel=1e-12)
    # at reference conditions and phi_m: B_m exactly
    assert float(flame.laminar_speed_undiluted(1.13, 298.0, 101325.0)) == pytest.approx(0.2632)
    # dilution: E_D(0) = 1, falls with the burned fraction and with C_DE
    assert float(flame.dilution_factor(0.0, 1.0)) == 1.0
    assert float(flame.dilution_factor(0.2, 1.0)) < float(flame.dilution_factor(0.1, 1.0))
    assert float(flame.dilution_factor(0.1, 1.5)) < float(flame.dilution_factor(0.1, 1.0))


def test_flame_sphere_geometry():
    """The flame's clipped sphere against the exact geometry of a sphere in a cylinder
    (the contacts are smoothed over 1 % of the bore radius: within 1e-4 relative)."""
    a, h = 0.036, 0.01

    def exact_volume(R):           # hemisphere, then cut by the piston, then the liner
        zmax = min(R, h)
        z1 = min(math.sqrt(max(R * R - a * a, 0.0)), zmax)
        return math.pi * a * a * z1 + math.pi * (R * R * (zmax - z1) - (zmax ** 3 - z1 ** 3)
                                                  / 3)
    # a small flame is a hemisphere
    R = 0.005
    assert float(flame.sphere_volume(R, a, h)) == pytest.approx(2 / 3 * math.pi * R ** 3,
                                                                rel=1e-12)
    # a flame that fills the chamber: the cylinder volume, (almost) no front left
    Rf = math.sqrt(a * a + h * h)
    assert float(flame.sphere_volume(Rf, a, h)) == pytest.approx(math.pi * a * a * h,
                                                                 rel=1e-4)
    assert float(flame.sphere_area(Rf, a, h)) < 1e-2 * math.pi * a * a   # smoothing: 0.3 %
    for R in [0.003, 0.0095, 0.0105, 0.012, 0.03, 0.0355, 0.0365, 0.0368]:
        assert float(flame.sphere_volume(R, a, h)) == pytest.approx(exact_volume(R),
                                                                    rel=1e-4)
        # area is dV/dR (of the smoothed volume) and the radius inverts the volume
        dR = 1e-8
        dV = (flame.sphere_volume(R + dR, a, h) - flame.sphere_volume(R - dR, a, h)) / (2 * dR)
        assert float(flame.sphere_area(R, a, h)) == pytest.approx(float(dV), rel=1e-5)
        assert float(flame.flame_radius(flame.sphere_volume(R, a, h), a, h)) == \
            pytest.approx(R, rel=1e-6)


PREMIXED = "p_start: 0.5 bar, T_start: 350 K, Xi_start: [0.0585, 0.08]"


def burn_angles(netlist, name, **mult):
    ov = {f"cyl.{k}": v for k, v in mult.items()}
    r = closed_cylinder(netlist, PREMIXED, spark=20.0, stop=120.0, name=name, overrides=ov)
    a = np.degrees(r.angle)
    xb = r["cyl.x_b"] / r["cyl.x_b"].max()
    return {q: float(np.interp(q, xb, a)) for q in (0.1, 0.5, 0.9)}


@pytest.mark.parametrize("name, lo, hi, earlier", [
    ("C_TFS", 1.0, 1.5, True),    # faster turbulent flame: earlier burn
    ("C_FKG", 1.0, 3.0, True),    # faster kernel growth: earlier
    ("C_TLS", 1.0, 2.0, False),   # longer Taylor scale: slower burn-up, later
    ("C_DE", 1.0, 1.5, False),    # stronger dilution effect: slower, later
])
def test_multipliers_move_the_burn_as_expected(netlist, name, lo, hi, earlier):
    a = burn_angles(netlist, f"{name}_lo.yaml", **{name: lo})
    b = burn_angles(netlist, f"{name}_hi.yaml", **{name: hi})
    if earlier:
        assert b[0.5] < a[0.5] - 0.2
    else:
        assert b[0.5] > a[0.5] + 0.2
    if name == "C_TFS":
        assert (b[0.9] - b[0.1]) < (a[0.9] - a[0.1])   # and a shorter burn


def sitthiracha_cd(x: float) -> float:
    """Sitthiracha (2006) Eq. 3-18: an inlet valve's discharge coefficient on its curtain
    area against L/D, as published (written out here, independent of valves.py)."""
    return 190.47 * x ** 4 - 143.13 * x ** 3 + 31.248 * x ** 2 - 2.5999 * x + 0.6913


@pytest.mark.parametrize("pa, pb", [(1.2e5, 1.0e5), (3e5, 1e5), (0.4e5, 1e5), (1e5, 0.3e5)])
def test_poppet_valve_flow_against_the_isentropic_nozzle(pa, pb):
    """At full lift (cam at the middle of its opening), both directions, choked and not."""
    D, Lmax = 0.026, 0.0085
    b = Bench("PoppetValve", D=f"{D} m", L_max=f"{Lmax} m", theta_open="100 deg",
              duration="200 deg", medium="air_const")
    b.attach("flange", "Fixed", phi0="200 deg")
    b.attach("port_a", "Ambient", p=f"{pa} Pa", T="320 K", medium="air_const")
    b.attach("port_b", "Ambient", p=f"{pb} Pa", T="290 K", medium="air_const")
    r = b.simulate("1 ms")
    # L/D 0.327 is past 0.2541, where the fit's effective area peaks and is held
    x = min(Lmax / D, 0.2541)
    CdA = 2 * sitthiracha_cd(x) * math.pi * D * (x * D)
    g, Rg = 1004.5 / (1004.5 - 287.05), 287.05
    ref = isentropic_mass_flow(CdA, pa, 320, pb, g, Rg) if pa > pb else \
        -isentropic_mass_flow(CdA, pb, 290, pa, g, Rg)
    assert r["dut.lift"][-1] == pytest.approx(Lmax, rel=1e-9)
    assert r["dut.m_flow"][-1] == pytest.approx(ref, rel=1e-6)


def test_poppet_valve_area_held_past_its_peak_and_bad_curve_refused():
    """The effective area of the fit, Cd(x) pi D^2 x, peaks at L/D 0.2541 at about half
    the port area (flow-bench data level off there, Heywood 1988 Sec. 6.3.2) and is held
    at higher lift; below, it is the fit on the curtain area; a curve that leaves (0, 1]
    is an error."""
    def area(D, L):
        b = Bench("PoppetValve", D=f"{D} m", L_max=f"{L} m", theta_open="100 deg",
                  duration="200 deg", medium="air_const")
        b.attach("flange", "Fixed", phi0="200 deg")
        b.attach("port_a", "Ambient", p="1.2 bar", T="300 K", medium="air_const")
        b.attach("port_b", "Ambient", p="1 bar", T="300 K", medium="air_const")
        return b.simulate("1 ms")["dut.CdA"][-1]

    D = 0.026
    assert area(D, 0.2 * D) == pytest.approx(2 * sitthiracha_cd(0.2) * math.pi * D * 0.2 * D,
                                             rel=1e-9)
    held = 2 * sitthiracha_cd(0.2541) * math.pi * D * 0.2541 * D
    for x in (0.2541, 0.3, 0.45):
        assert area(D, x * D) == pytest.approx(held, rel=1e-9), x
    ratio = held / (2 * math.pi / 4 * D ** 2)
    assert 0.45 < ratio < 0.55, ratio
    with pytest.raises(Exception, match="Cd_coeffs give a discharge coefficient"):
        Bench("PoppetValve", D="26 mm", L_max="8.5 mm", theta_open="100 deg",
              duration="200 deg", Cd_coeffs="[0.7, -3]").compile()


def test_throttle_area_and_flow():
    D, psi0 = 0.048, math.radians(5.0)
    for ang in (5.0, 20.0, 60.0):
        b = Bench("Throttle", D=f"{D} m", medium="air_const")
        b.attach("port_a", "Ambient", p="1 bar", T="298 K", medium="air_const")
        b.attach("port_b", "Ambient", p="0.4 bar", T="298 K", medium="air_const")
        b.attach("angle", "Constant", k=f"{ang} deg")
        r = b.simulate("1 ms")
        A = math.pi * D ** 2 / 4 * (1 - math.cos(psi0 + math.radians(ang)) / math.cos(psi0)) \
            + 1e-6
        assert r["dut.A"][-1] == pytest.approx(A, rel=1e-12)
        g = 1004.5 / (1004.5 - 287.05)
        ref = isentropic_mass_flow(0.8 * A, 1e5, 298, 0.4e5, g, 287.05)
        assert r["dut.m_flow"][-1] == pytest.approx(ref, rel=1e-6)


@pytest.mark.parametrize("leak", [0.0, 2e-6])
def test_three_way_valve_branches_and_leak(leak):
    """Routed to out_b (x = 1): the open branch flows as an orifice of Cd (A + A_leak),
    the closed one as an orifice of Cd A_leak, here backwards (its outlet is at the
    higher pressure), and exactly nothing without a leak."""
    A, Cd = 10e-4, 0.7
    b = Bench("ThreeWayValve", A=f"{A} m^2", A_leak=f"{leak} m^2", x_start=1,
              medium="air_const")
    b.attach("inlet", "Ambient", p="0.73 bar", T="410 K", medium="air_const")
    b.attach("out_a", "Ambient", p="1.01 bar", T="800 K", medium="air_const")
    b.attach("out_b", "Ambient", p="0.70 bar", T="300 K", medium="air_const")
    b.attach("command", "Constant", k="1")
    r = b.simulate("1 ms")
    g, Rg = 1004.5 / (1004.5 - 287.05), 287.05
    assert r["dut.x"][-1] == 1.0
    ref_b = isentropic_mass_flow(Cd * (A + leak), 0.73e5, 410, 0.70e5, g, Rg)
    assert r["dut.m_b"][-1] == pytest.approx(ref_b, rel=1e-6)
    if leak == 0.0:
        assert r["dut.m_a"][-1] == 0.0
    else:
        ref_a = -isentropic_mass_flow(Cd * leak, 1.01e5, 800, 0.73e5, g, Rg)
        assert r["dut.m_a"][-1] == pytest.approx(ref_a, rel=1e-6)


def test_chen_flynn_defaults_are_the_fit_to_the_published_friction_model():
    """The Chen-Flynn coefficients of the engine and of the MHSG controller's estimate
    are one set, the least-squares fit to Sandoval and Heywood's model (SAE
    2003-01-0725) of the paper's engine, re-derived here; the form holds that model
    within 0.05 bar over 1000-4000 rpm and intake pressures of 0.3-1.0 bar."""
    from cdasys.components.engine.crank import ChenFlynnFriction
    from cdasys.components.engine.friction_model import (
        CHEN_FLYNN,
        ENGINE_DESIGN,
        PEAK_PER_INTAKE,
        fit_chen_flynn,
        sandoval_heywood_fmep,
    )
    from cdasys.components.mhsg.controller import MHSGController
    fit = fit_chen_flynn()
    assert fit == pytest.approx(CHEN_FLYNN, rel=5e-4)
    for cls in (ChenFlynnFriction, MHSGController):
        assert tuple(getattr(cls, k).default for k in ("C0", "C1", "C2", "C3")) == CHEN_FLYNN
    N, P = np.meshgrid(np.linspace(1000, 4000, 13) * 2 * math.pi / 60,
                       np.linspace(0.3e5, 1.0e5, 8))
    ref = sandoval_heywood_fmep(ENGINE_DESIGN, N, P)["total"]
    c0, c1, c2, c3 = CHEN_FLYNN
    cf = c0 + c1 * PEAK_PER_INTAKE * P + c2 * N + c3 * N * N
    assert np.max(np.abs(cf - ref)) < 0.05e5


def test_sandoval_heywood_friction_of_a_1_6_l_engine_is_in_the_published_range():
    """The model's rubbing and accessory FMEP of the paper's engine: each term positive,
    rising with speed and with intake pressure, and the total in the bands of the
    independent review (issue 15) at part load: 0.6-1.0 bar at 1000 rpm, 0.75-1.25 bar
    at 3000 rpm (Patton, Nitschke and Heywood, SAE 890836, less the ~25 % of recent
    engines: Sandoval and Heywood, SAE 2003-01-0725; Heywood 1988 Sec. 13.5)."""
    from cdasys.components.engine.friction_model import ENGINE_DESIGN, sandoval_heywood_fmep
    w = np.array([1000.0, 2000.0, 3000.0, 4000.0]) * 2 * math.pi / 60
    f = sandoval_heywood_fmep(ENGINE_DESIGN, w, 0.4e5)
    assert all(np.all(v > 0) for v in f.values())
    assert np.all(np.diff(f["total"]) > 0)
    assert np.all(sandoval_heywood_fmep(ENGINE_DESIGN, w, 0.8e5)["total"] > f["total"])
    assert 0.6e5 <= f["total"][0] <= 1.0e5 and 0.75e5 <= f["total"][2] <= 1.25e5
    with pytest.raises(ValueError, match="valvetrain"):
        type(ENGINE_DESIGN)(**{**ENGINE_DESIGN.__dict__, "valvetrain": "desmo"})
