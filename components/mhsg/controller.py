"""The in-cylinder-pressure-based MHSG torque controller of the paper (Eqs. 9-15), and a
limit-aware variant, as a sampled block run once per engine cycle."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..base import Parameter, RealInput, SampledBlock, TableOutput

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


class MHSGController(SampledBlock):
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

    method = "paper": the above. Where the profile needs more than the MHSG can give, the
    MHSG clips the (lead-compensated) set-point and the reduction falls.
    method = "limit_aware": steps 2 and 3's lead are replaced by the set-point, within
    +-T_max and +-P_max / w_m at every angle (w_m from the last cycle's speed), whose
    first-order MHSG response minimises the torque deviation of TQ_eng + ratio * T_m over
    the cycle: a quadratic programme (CasADi, IPOPT) with the lag written out and a small
    weight on the MHSG torque (the cheapest of the best profiles); the dead-time advance
    follows. method = "none": no MHSG torque.

    Output: `profile`, the MHSG set-point over the next cycle (1440 values from 0 deg).
    The last estimate of the engine torque is kept in `state["estimate"]`.
    """

    method = Parameter(kind="str", default="paper", choices=("none", "paper", "limit_aware"),
                       description="which controller")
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
    C0 = Parameter("Pa", 0.5e5, "Chen-Flynn constant")
    C1 = Parameter("1", 0.005, "Chen-Flynn coefficient of PcylMax")
    C2 = Parameter("Pa*s/rad", 0.2e5 / (1000 * 2 * math.pi / 60), "Chen-Flynn speed")
    C3 = Parameter("Pa*s^2/rad^2", 0.05e5 / (1000 * 2 * math.pi / 60) ** 2,
                   "Chen-Flynn speed squared")
    ratio = Parameter("1", 2.67, "pulley ratio")
    T_max = Parameter("N*m", 100.0, "MHSG torque limit")
    P_max = Parameter("W", 10e3, "MHSG power limit")
    tau = Parameter("s", 3e-3, "MHSG time constant (cancelled by the lead)")
    T_d = Parameter("s", 2e-3, "MHSG dead time (compensated by the shift)")
    Kc = Parameter("1", 1.0, "lead gain K_c")
    omega = Parameter("1", 0.1, "lead attenuation factor (0 < omega < 1)", min=0.0, max=1.0)
    weight = Parameter("1", 1e-4, "limit-aware: weight of the MHSG torque")
    p = RealInput("Pa", "cylinder pressures (sensors)", size=4)
    w = RealInput("rad/s", "crank speed")
    profile = TableOutput("N*m", size="n", description="MHSG torque set-point, next cycle")

    # -- the parts, usable on their own ------------------------------------------------
    def engine_torque(self, theta: np.ndarray, p: np.ndarray, w: np.ndarray,
                      t: np.ndarray) -> dict[str, np.ndarray]:
        """Eqs. 9-13 on one cycle: theta (absolute crank angle), p (n_cyl x N), w, t."""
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
        peaks = p.max(axis=1)
        firing = peaks[peaks > 0.5 * peaks.max()]
        N_mean = float(np.trapezoid(w, t) / (t[-1] - t[0]))
        fmep = P["C0"] + P["C1"] * float(firing.mean()) + P["C2"] * N_mean + \
            P["C3"] * N_mean ** 2
        fric = -fmep * P["V_d"] / (4 * math.pi) * np.ones_like(theta)
        return {"indicated": ind, "reciprocating": rec, "inertia": iner, "friction": fric,
                "engine": ind + rec + iner + fric}

    def desired(self, T_eng: np.ndarray) -> np.ndarray:
        """Eq. 14 at the MHSG shaft."""
        k = len(T_eng) // 4
        return 0.5 * (np.roll(T_eng, k) - T_eng) / self.param["ratio"]

    def limits(self, w: np.ndarray) -> np.ndarray:
        wm = np.abs(w) * self.param["ratio"]
        return np.minimum(self.param["T_max"], self.param["P_max"] / np.maximum(wm, 1.0))

    def limit_aware(self, T_eng: np.ndarray, L: np.ndarray, period: float) -> np.ndarray:
        """The set-point within the limits whose MHSG response minimises the torque
        deviation of T_eng + ratio * T_m over the cycle: a quadratic programme on a 2 deg
        grid, with the MHSG's first-order lag written out (exact discretisation,
        periodic) and the limits on the set-point (CasADi, IPOPT). Returns the set-point
        at the MHSG (before its dead time) on the fine grid."""
        import casadi as ca
        m = 4
        Tc = T_eng.reshape(-1, m).mean(axis=1)
        Lc = L.reshape(-1, m).min(axis=1)
        nc = len(Tc)
        k = nc // 4
        r = float(self.param["ratio"])
        a = math.exp(-period / nc / float(self.param["tau"]))
        key = (nc, round(a, 12))
        if self.__dict__.get("_qp_key") != key:
            u = ca.SX.sym("u", nc)
            y = ca.SX.sym("y", nc)
            Tp = ca.SX.sym("T", nc)
            tot = Tp + r * y
            shift = ca.vertcat(tot[nc - k:], tot[:nc - k])      # T(theta - 180 deg)
            J = ca.sumsqr(tot - shift) + self.param["weight"] * ca.sumsqr(r * y)
            ynext = ca.vertcat(y[1:], y[0])                       # periodic
            g = ynext - (a * y + (1 - a) * u)                     # the lag, ZOH-exact
            self.__dict__["_qp"] = ca.nlpsol(
                "mhsg_qp", "ipopt", {"x": ca.vertcat(u, y), "p": Tp, "f": J, "g": g},
                {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                 "ipopt.tol": 1e-9})
            self.__dict__["_qp_key"] = key
        y0 = np.clip(self.desired(Tc), -Lc, Lc)
        big = 1e6
        sol = self.__dict__["_qp"](x0=np.concatenate([y0, y0]), p=Tc, lbg=0, ubg=0,
                                   lbx=np.concatenate([-Lc, -big * np.ones(nc)]),
                                   ubx=np.concatenate([Lc, big * np.ones(nc)]))
        uc = np.array(sol["x"]).ravel()[:nc]
        grid_c = (np.arange(nc) + 0.5) * m
        return np.interp(np.arange(len(T_eng)), grid_c, uc, period=len(T_eng))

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
        pg = np.array([np.interp(grid, ang, pi) for pi in p])
        wg = np.interp(grid, ang, buffers["w"])
        tg = np.interp(grid, ang, buffers["t"])
        parts = self.engine_torque(grid, pg, wg, tg)
        self.state["estimate"] = {"angle": grid, **parts}
        period = float(buffers["t"][-1] - buffers["t"][0])
        if P["method"] == "limit_aware":
            u = self.limit_aware(parts["engine"], self.limits(wg), period)
            self.state["desired"] = u
            return {"profile": self.compensate(u, period, lead=False)}
        y = self.desired(parts["engine"])
        self.state["desired"] = y
        return {"profile": self.compensate(y, period)}
