"""The MHSG and the pulley that joins it to the crank."""

from __future__ import annotations

from .. import fn
from ..base import (
    Component,
    Flange,
    Parameter,
    Pin,
    Port,
    RealInput,
    RealOutput,
    Variable,
    der,
    eq,
)
from ..fluid.media import _k
from ..signal.tables import bilinear


class Pulley(Component):
    """Belt drive of the MHSG: the MHSG turns `ratio` times faster than the crank
    (paper Table 2: 2.67). Rigid belt (an ideal gear without losses)::

        flange_mhsg.phi = ratio * flange_crank.phi
        flange_crank.tau + ratio * flange_mhsg.tau = 0

    Parameters:
        ratio [1] = 2.67: MHSG speed / crank speed
    """

    ratio = Parameter("1", 2.67, "MHSG speed / crank speed", min=0.0, min_inclusive=False)
    flange_crank = Port(Flange, optional=False)
    flange_mhsg = Port(Flange, optional=False)

    def equations(self):
        return [eq(self.flange_mhsg.phi, self.ratio * self.flange_crank.phi),
                eq(self.flange_crank.tau + self.ratio * self.flange_mhsg.tau,
                   0 * self.flange_crank.tau)]


class MHSG(Component):
    """48V mild-hybrid starter-generator: a torque source with the first-order response
    of paper Eq. 8, T_m(s) = K / (tau s + 1) T_ref(s), and torque and power limits at its
    shaft (paper Table 2: +-100 N m, +-10 kW). The inverter limits the set-point it
    accepts, and the torque is clipped to the limit at every instant as well::

        T_lim = min(T_max, P_max / |w|)
        tau(w) der(x) = K clip(tau_ref, -T_lim, T_lim) - x
        tau_m = clip(x, -T_lim, T_lim)
        flange.tau = -tau_m,  w = der(flange.phi)
        P_mech = tau_m w,  eta = map(|w|, |tau_m|),
        P_el = P_mech / eta (motoring) or P_mech eta (generating)
        electrical pins, with the inverter's DC-link capacitor C_dc:
        v_dc = p.v - n.v,  C_dc der(v_dc) = p.i - P_el / v_dc,  n.i = -p.i

    The dead time e^(-T_d s) of Eq. 8 is in the set-point path: the set-point profile is
    read T_d late (`ProfileSource` with `delay`), which is exact for a profile over crank
    angle. tau from a table over the MHSG speed; the paper gives no numbers: 3 ms
    (public data on 48V belt starter-generators suggests a few ms; unverified). The
    efficiency of machine and inverter from a map over speed and |torque| (bilinear,
    clamped): the default is an illustrative map, 0.65-0.91, of the shape public data
    on 48V belt starter-generators show (values unverified: give the machine's own).
    The rotor inertia is a separate Inertia.

    Parameters:
        K [1] = 1, T_max [N*m] = 100, P_max [W] = 10 kW,
        C_dc [F] = 1 mF (typical of a 48V inverter; unverified)
        tau_speeds [rad/s], tau_table [s]: time constant against speed
        eta_speeds [rad/s], eta_torques [N*m], eta_table [1]: the efficiency map
        (row-major, a row per speed)
    """

    K = Parameter("1", 1.0, "DC gain")
    T_max = Parameter("N*m", 100.0, "torque limit at the shaft", min=0.0)
    P_max = Parameter("W", 10e3, "power limit at the shaft", min=0.0)
    eta_speeds = Parameter("rad/s", [0.0, 300.0, 600.0, 1000.0],
                           "speeds of the efficiency map", kind="array", structural=True)
    eta_torques = Parameter("N*m", [0.0, 25.0, 50.0, 100.0],
                            "|torques| of the efficiency map", kind="array", structural=True)
    eta_table = Parameter("1", [0.70, 0.75, 0.72, 0.65,
                                0.80, 0.90, 0.88, 0.84,
                                0.82, 0.91, 0.90, 0.86,
                                0.80, 0.89, 0.88, 0.85],
                          "efficiency of machine and inverter (row per speed)", kind="array",
                          min=0.0, max=1.0, min_inclusive=False)
    C_dc = Parameter("F", 1e-3, "DC-link capacitance of the inverter", min=0.0,
                     min_inclusive=False)
    tau_speeds = Parameter("rad/s", [0.0, 2000.0], "speeds of the time-constant table",
                           kind="array", structural=True)
    tau_table = Parameter("s", [3e-3, 3e-3], "time constant at tau_speeds", kind="array")
    tau_ref = RealInput("N*m", "torque set-point at the MHSG shaft")
    tau_m = RealOutput("N*m", "actual torque at the MHSG shaft (motoring positive)")
    P_el = RealOutput("W", "electric power drawn (negative: generating)")
    x = Variable("N*m", description="first-order state of the torque response")
    w = Variable("rad/s", 280.0, "MHSG speed")
    P_mech = Variable("W", description="mechanical power at the shaft", nominal=1e3)
    T_lim = Variable("N*m", 100.0, "torque limit at this speed")
    v_dc = Variable("V", 48.0, "DC-link voltage")
    flange = Port(Flange, optional=False)
    p = Port(Pin)
    n = Port(Pin)

    def equations(self):
        tau = fn.interp(fn.abs_(self.w), self.tau_speeds, self.tau_table)
        wabs = fn.smooth_abs(self.w, _k(self.w, 1.0, "rad/s"))
        s = fn.step(self.P_mech, _k(self.P_mech, 1.0, "W"))
        eta = bilinear(fn.abs_(self.w), fn.abs_(self.tau_m), self.eta_speeds,
                       self.eta_torques, self.eta_table)
        return [
            eq(self.w, der(self.flange.phi)),
            eq(tau * der(self.x), self.K * fn.clip(self.tau_ref, -self.T_lim, self.T_lim)
               - self.x, "first order (Eq. 8)"),
            eq(self.T_lim, fn.fmin(self.T_max, self.P_max / wabs)),
            eq(self.tau_m, fn.clip(self.x, -self.T_lim, self.T_lim)),
            eq(self.flange.tau, -self.tau_m),
            eq(self.P_mech, self.tau_m * self.w),
            eq(self.P_el, s * self.P_mech / eta + (1 - s) * self.P_mech * eta),
            eq(self.v_dc, self.p.v - self.n.v),
            eq(self.C_dc * der(self.v_dc), self.p.i - self.P_el / self.v_dc),
            eq(self.n.i, -self.p.i),
        ]


