"""The in-cylinder-pressure-based MHSG torque controller of the paper (Eqs. 9-15), and a
limit-aware variant (its QP: limit_aware.py), as a sampled block run once per engine
cycle."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..base import ComponentError, Parameter, RealInput, SampledBlock, TableOutput
from ..engine.friction_model import CHEN_FLYNN
from ..engine.schedule import SCHEDULE_ENGINE_PARAMETERS, FiringScheduleParameters, firing_peak_mean
from .indices import firing_mean
from .limit_aware import LimitAwareQP
from .prediction import predict

N_GRID = 1440          # 0.5 deg over a 720 deg cycle
CYCLE = 4 * math.pi


def lead_response(Kc: float, tau: float, omega: float, w: np.ndarray) -> np.ndarray:
    """Frequency response of the phase-lead compensator of paper Eq. 15,
    T_c(s) = K_c (tau s + 1) / (omega tau s + 1), at angular frequencies w [rad/s]."""
    s = 1j * np.asarray(w, dtype=float)
    return Kc * (tau * s + 1.0) / (omega * tau * s + 1.0)


def periodic_filter(u: np.ndarray, period: float, response: Any) -> np.ndarray:
    """The periodic steady-state output of an LTI filter for a periodic input u sampled
    uniformly over one period [s]: each harmonic times the filter's response there."""
    U = np.fft.rfft(u)
    w = 2 * math.pi * np.fft.rfftfreq(len(u), d=period / len(u))
    return np.fft.irfft(U * response(w), n=len(u))


def slider_crank_torque(p: np.ndarray, theta: np.ndarray, B: float, S: float, l: float,
                        p_cc: float) -> np.ndarray:
    """Paper Eq. 9 with the rod angle: (p - p_cc) A R (sin theta + cos theta tan alpha)."""
    r = S / 2
    A = math.pi * B * B / 4
    sa = r / l * np.sin(theta)
    tan_a = sa / np.sqrt(1 - sa * sa)
    return (p - p_cc) * A * r * (np.sin(theta) + np.cos(theta) * tan_a)


def reciprocating_torque(w: np.ndarray, theta: np.ndarray, S: float, l: float,
                         m_rec: float) -> np.ndarray:
    """Inertia torque of a reciprocating mass: -m_rec w^2 s'(theta) s''(theta)."""
    from ..engine import geometry as geo
    return -m_rec * w ** 2 * np.asarray(geo.piston_velocity_factor(theta, S, l)) * \
        np.asarray(geo.piston_acceleration_factor(theta, S, l))


class MHSGController(FiringScheduleParameters, SampledBlock):
    """In-cylinder-pressure-based MHSG torque controller (paper Sec. 4), once per cycle.

    From the last cycle's cylinder pressures, sampled every 0.5 deg (`resolution`), and
    crank speed:

    1. engine torque (Eqs. 9-13): TQ_ind = sum_i (p_i - p_cc) A R (sin t_i + cos t_i
       tan a_i); TQ_iner = -I_eff dw/dt; FMEP = C0 + C1 PcylMax + C2 N + C3 N^2 (Chen-
       Flynn, the mean of the firing cylinders' peaks, the cycle's mean speed);
       TQ_fric = -FMEP V_d / (4 pi); TQ_eng = TQ_ind + TQ_iner + TQ_fric (+ the inertia
       torque of the reciprocating masses when m_rec > 0, which Eq. 9-13 leave out);
    2. desired crank-side torque (Eq. 14): TQ_des = (TQ_eng(t - 180 deg) - TQ_eng(t)) / 2,
       at the MHSG shaft TQ_des / ratio;
    3. dynamic compensation, for the next complete cycle: the profile is advanced by the
       MHSG dead time T_d (in angle, from the current cycle period) and passed through
       the phase-lead compensator K_c (tau s + 1)/(omega tau s + 1) (Eq. 15), which cancels
       the MHSG's lag pole; both as the periodic steady state (harmonic by harmonic).

    method = "paper": the above, literally (Eq. 14 is of the paper's four-cylinder engine:
    n_cyl = 4). Where the profile needs more than the MHSG can give, the MHSG clips the
    (lead-compensated) set-point and the reduction falls.
    method = "general": step 2 for any engine of n_cyl evenly spaced cylinders, firing
    interval Delta = 720 deg / n_cyl, and any deactivation pattern: the engine torque made
    equal to its mean over the n_cyl firing-interval shifts,

        TQ_des(t) = mean_{k=0..n_cyl-1} TQ_eng(t - k Delta) - TQ_eng(t)

    (`indices.firing_mean`; at the MHSG shaft / ratio), the least MHSG torque (in the
    RMS sense: the mean of the shifts is an orthogonal projection) that makes the total
    repeat every firing interval; then step 3. For n_cyl = 4 and a trace that repeats
    every 360 deg (two cylinders 360 deg apart deactivated, the paper's CDA mode, or
    a cycle with no 720 deg order) it is Eq. 14: the mean of T(t), T(t - 180), T(t - 360)
    = T(t), T(t - 540) = T(t - 180) is (T(t) + T(t - 180)) / 2.
    method = "limit_aware": steps 2 and 3's lead are replaced by the set-point, within
    +-T_max and +-P_max / w_m at every angle (w_m from the last cycle's speed), whose
    first-order MHSG response minimises the torque deviation (the general index, shift by
    Delta) of TQ_eng + ratio * T_m over the cycle, with a small weight on the MHSG torque
    (the cheapest of the best profiles): a box-constrained least squares on a 2 deg grid,
    solved exactly by `LimitAwareQP` (banded primal-dual active set, warm-started from
    the last cycle; interior point for a cold start). Without limits and lag and with the
    weight -> 0 its MHSG torque is the general target. The dead-time advance follows.
    method = "none": no MHSG torque.

    n_cyl (default 4) must equal the length of theta_tdc, the firing TDCs evenly spaced.
    With an engine: section in the netlist, n_cyl, theta_tdc, V_d and the schedule
    (mode, cda_cylinders, switch_cycles, skip_fire, skip_from) are its engine data.

    predict = "last_cycle" (default): the engine torque of the next cycle is the last
    cycle's; "schedule": where the firing schedule (skip-fire, a mode switch) changes a
    cylinder's event from burning to not or back, its pressure is the last trace of its
    kind instead (components/mhsg/prediction.py).

    Output: `profile`, the MHSG set-point over the next cycle (1440 values from 0 deg).
    The last estimate of the engine torque is kept in `state["estimate"]`.
    """

    engine_parameters = {"n_cyl": "cylinders", "theta_tdc": "tdc", "V_d": "displacement",
                         **SCHEDULE_ENGINE_PARAMETERS}
    method = Parameter(kind="str", default="paper",
                       choices=("none", "paper", "general", "limit_aware"),
                       description="which controller")
    n_cyl = Parameter(kind="int", default=4, description="number of cylinders (evenly "
                      "spaced: the firing interval is 720 deg / n_cyl)")
    n = Parameter(kind="int", default=N_GRID, description="number of profile values")
    B = Parameter("m", 0.072, "bore")
    S = Parameter("m", 0.097, "stroke")
    l_rod = Parameter("m", 0.1522, "connecting rod")
    p_cc = Parameter("Pa", 1e5, "crankcase pressure")
    theta_tdc = Parameter("rad", [0.0, 3 * math.pi, math.pi, 2 * math.pi],
                          "firing TDC of each cylinder (1-3-4-2)", kind="array",
                          structural=True)
    m_rec = Parameter("kg", 0.0, "reciprocating mass per cylinder in the estimate")
    I_eff = Parameter("kg*m^2", 0.12, "effective inertia of the crank (Eq. 10)")
    V_d = Parameter("m^3", 1.58e-3, "engine displacement")
    # the engine's friction (ChenFlynnFriction): the same coefficients
    C0 = Parameter("Pa", CHEN_FLYNN[0], "Chen-Flynn constant")
    C1 = Parameter("1", CHEN_FLYNN[1], "Chen-Flynn coefficient of PcylMax")
    C2 = Parameter("Pa*s/rad", CHEN_FLYNN[2], "Chen-Flynn speed")
    C3 = Parameter("Pa*s^2/rad^2", CHEN_FLYNN[3], "Chen-Flynn speed squared")
    ratio = Parameter("1", 2.67, "pulley ratio")
    T_max = Parameter("N*m", 100.0, "MHSG torque limit")
    P_max = Parameter("W", 10e3, "MHSG power limit")
    tau = Parameter("s", 3e-3, "MHSG time constant (cancelled by the lead)")
    T_d = Parameter("s", 2e-3, "MHSG dead time (compensated by the shift)")
    Kc = Parameter("1", 1.0, "lead gain K_c")
    omega = Parameter("1", 0.1, "lead attenuation factor (0 < omega < 1)", min=0.0, max=1.0)
    weight = Parameter("1", 1e-4, "limit-aware: weight of the MHSG torque")
    predict = Parameter(kind="str", default="last_cycle", choices=("last_cycle", "schedule"),
                        description="the next cycle's torque: the last cycle's, or from "
                        "the firing schedule where it changes")
    injection_lead = Parameter("rad", math.radians(300.0), "injection before firing TDC "
                               "(the Cylinder's SOI 420 deg): the cycle of an event's fuel")
    p = RealInput("Pa", "cylinder pressures (sensors), one per cylinder", size="n_cyl")
    w = RealInput("rad/s", "crank speed")
    profile = TableOutput("N*m", size="n", description="MHSG torque set-point, next cycle")

    # -- the parts, usable on their own ------------------------------------------------
    def engine_torque(self, theta: np.ndarray, p: np.ndarray, w: np.ndarray,
                      t: np.ndarray, burned: np.ndarray | None = None,
                      ahead: float = 0.0) -> dict[str, np.ndarray]:
        """Eqs. 9-13 on one cycle: theta (absolute crank angle), p (n_cyl x N), w, t;
        `burned` the cylinders whose peaks are firing ones (Chen-Flynn's PcylMax; default:
        by the schedule, as the engine's CycleMonitor, for the events `ahead` deg after
        those of theta: a prediction of the next cycle)."""
        P = self.param
        tdc = np.asarray(P["theta_tdc"], dtype=float)
        ind = np.zeros_like(theta)
        rec = np.zeros_like(theta)
        for i in range(p.shape[0]):
            th = theta - tdc[i]
            ind += slider_crank_torque(p[i], th, P["B"], P["S"], P["l_rod"], P["p_cc"])
            if P["m_rec"] > 0:
                rec += reciprocating_torque(w, th, P["S"], P["l_rod"], P["m_rec"])
        dw_dt = w * np.gradient(w, theta)           # dw/dt = w dw/dtheta
        iner = -P["I_eff"] * dw_dt
        peaks, fired = self.event_peaks(np.degrees(tdc), np.degrees(theta), p, ahead)
        if burned is None:
            burned = fired
        N_mean = float(np.trapezoid(w, t) / (t[-1] - t[0]))
        fmep = P["C0"] + P["C1"] * firing_peak_mean(peaks, burned) + \
            P["C2"] * N_mean + P["C3"] * N_mean ** 2
        fric = -fmep * P["V_d"] / (4 * math.pi) * np.ones_like(theta)
        return {"indicated": ind, "reciprocating": rec, "inertia": iner, "friction": fric,
                "engine": ind + rec + iner + fric}

    def check_parameters(self) -> None:
        n_cyl = int(self.param["n_cyl"])
        tdc = np.atleast_1d(np.asarray(self.param["theta_tdc"], dtype=float))
        if n_cyl < 1 or len(tdc) != n_cyl:
            raise ComponentError(f"theta_tdc has {len(tdc)} angles for n_cyl = {n_cyl}",
                                 self.name, "give one firing TDC per cylinder")
        d = np.diff(np.sort(np.mod(np.degrees(tdc), 720.0)))
        gaps = np.append(d, 720.0 - np.sum(d))
        if not np.allclose(gaps, 720.0 / n_cyl, atol=1e-6):
            raise ComponentError(f"theta_tdc is not evenly spaced by 720 deg / n_cyl = "
                                 f"{720.0 / n_cyl:g} deg", self.name, "the torque targets "
                                 "shift by the firing interval of an evenly firing engine")
        meth = self.param["method"]
        if meth == "paper" and n_cyl != 4:
            raise ComponentError(f"method paper is Eq. 14 of the four-cylinder engine; this "
                                 f"one has n_cyl = {n_cyl}", self.name,
                                 "use method: general (the same for four cylinders)")
        n = int(self.param["n"])
        if meth == "limit_aware" and not self.param["weight"] > 0:
            raise ComponentError("the limit-aware QP needs a positive weight", self.name,
                                 "the default is 1e-4")
        if meth == "limit_aware" and (n % 4 or (n // 4) % n_cyl or n // 4 // n_cyl < 3):
            raise ComponentError(f"the limit-aware QP's grid of n / 4 = {n / 4:g} points "
                                 f"is not a multiple of n_cyl = {n_cyl}", self.name,
                                 "n must be a multiple of 4 n_cyl (the default 1440 is, for "
                                 "n_cyl = 1-6, 8, 9, 10, 12, ...)")

    @property
    def cylinders(self) -> int:
        """The engine's number of cylinders, n_cyl (the firing interval: 720 deg / n_cyl)."""
        return int(self.param["n_cyl"])

    def paper_target(self, T_eng: np.ndarray) -> np.ndarray:
        """Eq. 14 at the MHSG shaft: (T_eng(theta - 180 deg) - T_eng(theta)) / 2 / ratio,
        the shift a quarter of the samples (the four-cylinder's firing interval)."""
        k = len(T_eng) // 4
        return 0.5 * (np.roll(T_eng, k) - T_eng) / self.param["ratio"]

    def general_target(self, T_eng: np.ndarray) -> np.ndarray:
        """The general target at the MHSG shaft: (mean_k T_eng(theta - k Delta) -
        T_eng(theta)) / ratio, k = 0..n_cyl-1, Delta = 720 deg / n_cyl."""
        return (firing_mean(T_eng, self.cylinders) - np.asarray(T_eng, dtype=float)) / \
            self.param["ratio"]

    def desired(self, T_eng: np.ndarray, method: str | None = None) -> np.ndarray:
        """The desired MHSG torque of `method` (default: the block's): Eq. 14 for
        "paper", the general target for "general" and "limit_aware" (its unconstrained,
        lag-free limit)."""
        meth = method or self.param["method"]
        if meth == "paper":
            return self.paper_target(T_eng)
        return self.general_target(T_eng)

    def limits(self, w: np.ndarray) -> np.ndarray:
        wm = np.abs(w) * self.param["ratio"]
        return np.minimum(self.param["T_max"], self.param["P_max"] / np.maximum(wm, 1.0))

    def limit_aware(self, T_eng: np.ndarray, L: np.ndarray, period: float) -> np.ndarray:
        """The set-point within the limits whose MHSG response minimises the torque
        deviation of T_eng + ratio * T_m over the cycle, plus weight * |ratio T_m|^2: the
        QP of `LimitAwareQP` on a 2 deg grid (block means of T_eng, block minima of L, the
        lag factor a = exp(-(period / n_c) / tau)), warm-started with the last cycle's
        active sets (kept in state["qp"]). Returns the set-point at the MHSG (before its
        dead time) on the fine grid: linear between the 2 deg values, within +-L."""
        m = 4
        T_eng = np.asarray(T_eng, dtype=float)
        L = np.asarray(L, dtype=float)
        Tc = T_eng.reshape(-1, m).mean(axis=1)
        Lc = L.reshape(-1, m).min(axis=1)
        nc = len(Tc)
        a = math.exp(-period / nc / float(self.param["tau"]))
        key = (nc, self.cylinders)
        qp = self.__dict__.get("_qp")
        if qp is None or (qp.n, qp.m) != key:
            qp = self.__dict__["_qp"] = LimitAwareQP(nc, self.cylinders)
        state = getattr(self, "state", None)
        prev = state.get("qp") if isinstance(state, dict) else None
        warm = prev.get("status") if isinstance(prev, dict) else None
        uc, info = qp.solve(Tc, Lc, a, float(self.param["ratio"]),
                            float(self.param["weight"]), status=warm)
        if isinstance(state, dict):
            state["qp"] = info
        grid_c = np.arange(nc) * m + (m - 1) / 2        # the centres of the blocks
        u = np.interp(np.arange(len(T_eng)), grid_c, uc, period=len(T_eng))
        return np.clip(u, -L, L)

    def compensate(self, y: np.ndarray, period: float, lead: bool = True) -> np.ndarray:
        """Delay advance and (with `lead`) the phase lead of Eq. 15, as the periodic
        steady state."""
        P = self.param

        def response(w: np.ndarray) -> np.ndarray:
            c = lead_response(P["Kc"], P["tau"], P["omega"], w) if lead else 1.0
            return c * np.exp(1j * w * P["T_d"])

        return periodic_filter(y, period, response)

    # -- the sampled block ---------------------------------------------------------------
    def update(self, t, inputs, buffers):
        P = self.param
        n = int(P["n"])
        ang = buffers.get("angle")
        if P["method"] == "none" or ang is None or ang[-1] - ang[0] < CYCLE - 1e-6:
            return {"profile": np.zeros(n)}
        grid = ang[-1] - CYCLE + np.arange(n) * CYCLE / n
        p = np.atleast_2d(buffers["p"])
        if p.shape[0] != self.cylinders:
            raise ValueError(f"{self.name}: {p.shape[0]} cylinder pressures for n_cyl = "
                             f"{self.cylinders}")
        pg = np.array([np.interp(grid, ang, pi) for pi in p])
        if P["predict"] == "schedule":
            pg, changed = predict(self.state, self.schedule, np.degrees(P["theta_tdc"]),
                                  np.degrees(grid), pg)
            self.state["predicted_share"] = float(np.mean(changed))
        wg = np.interp(grid, ang, buffers["w"])
        tg = np.interp(grid, ang, buffers["t"])
        # the friction estimate of the cycle predicted: the schedule's next cycle, or
        # (predict last_cycle) the one just finished
        ahead = 720.0 if P["predict"] == "schedule" else 0.0
        parts = self.engine_torque(grid, pg, wg, tg, ahead=ahead)
        self.state["estimate"] = {"angle": grid, **parts}
        period = float(buffers["t"][-1] - buffers["t"][0])
        if P["method"] == "limit_aware":
            u = self.limit_aware(parts["engine"], self.limits(wg), period)
            self.state["desired"] = u
            return {"profile": self.compensate(u, period, lead=False)}
        y = self.desired(parts["engine"])           # Eq. 14 (paper) or the general target
        self.state["desired"] = y
        return {"profile": self.compensate(y, period)}
