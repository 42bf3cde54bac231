"""Air-path parts of the CDA engine: the three-way exhaust valve, heat exchangers
(intercooler, EGR cooler) and the 48V electric supercharger."""

from __future__ import annotations

import math

from .. import fn
from ..base import (
    Component,
    FluidPort,
    Parameter,
    Port,
    RealInput,
    RealOutput,
    Variable,
    der,
    eq,
    inStream,
)
from ..fluid.flow import DP_SMALL, two_way
from ..fluid.media import MEDIA_NAMES, _k, medium
from ..fluid.streams import mixture, stream_flow
from ..fluid.valves import PartialRestriction


def actuator_equations(comp, command, opening):  # noqa: ANN001, ANN201
    """A first-order valve actuator that closes exactly: the actuator state aims 5 % past
    the end stops, the opening is the state clipped to 0..1, so a closed valve has no
    leak at all (an exactly closed loop conserves its mass)."""
    target = 0.5 + 1.1 * (fn.clip(command, 0.0, 1.0) - 0.5)
    return eq(comp.tau_act * der(comp.x_act), target - comp.x_act), \
        eq(opening, fn.clip(comp.x_act, 0.0, 1.0))


class ThreeWayValve(Component):
    """A commanded diverter: one inlet, two outlets (the paper's three-way exhaust valve).

    command = 0 routes the inlet to out_a (the main exhaust), 1 to out_b (back to intake
    manifold 2: the closed loop of the deactivated cylinders). Two restrictions share the
    inlet, with areas A (1 - x) + A_leak and A x + A_leak (x the actuator position, first
    order, exactly 0 or 1 at the end stops; A_leak the leakage of a closed branch, e.g. past
    the flap's seat), isentropic flow both ways, no storage::

        m_a = two_way(Cd (A (1 - x) + A_leak), inlet -> out_a)
        m_b = two_way(Cd (A x + A_leak), inlet -> out_b)
        inlet.m_flow = m_a + m_b,  out_a.m_flow = -m_a,  out_b.m_flow = -m_b
        h, Xi, T leaving at every port = the mixture of the actual inflows through the
        three ports (stream semantics, `fluid/streams.py`: exactly conservative at every
        flow, in every combination of flow directions)

    The flow law of a branch takes its upstream state from the inlet's side when it flows
    out of the inlet (the flap's node is fed by the inlet in normal operation; with both
    branches flowing into the node this is an approximation of the flow rate only: what
    each flow carries is always the exact mixture).

    Parameters:
        A [m^2]: flow area of a branch fully open; Cd [1] = 0.7; tau_act [s] = 0.05
        A_leak [m^2] = 0: leakage area of a closed branch (0: it closes exactly)
        x_start [1] = 0: actuator position at the start
    """

    A = Parameter("m^2", description="flow area of a branch fully open", min=0.0,
                  min_inclusive=False)
    Cd = Parameter("1", 0.7, "discharge coefficient", min=0.0, max=1.0)
    tau_act = Parameter("s", 0.05, "actuator time constant", min=0.0, min_inclusive=False)
    A_leak = Parameter("m^2", 0.0, "leakage area of a closed branch", min=0.0)
    x_start = Parameter("1", 0.0, "position at the start (0: to out_a)", min=-0.05, max=1.05)
    medium = Parameter(kind="str", default="engine_gas", choices=MEDIA_NAMES,
                       description="gas medium")
    dp_small = Parameter("Pa", DP_SMALL, "regularisation of the flow law near zero flow",
                         min=0.0, min_inclusive=False)
    command = RealInput("1", "0: to out_a (main exhaust), 1: to out_b (recirculation)")
    x_act = Variable("1", description="actuator state")
    x = Variable("1", description="position, 0..1")
    m_a = Variable("kg/s", description="flow inlet -> out_a", nominal=0.01)
    m_b = Variable("kg/s", description="flow inlet -> out_b", nominal=0.01)
    inlet = Port(FluidPort)
    out_a = Port(FluidPort)
    out_b = Port(FluidPort)

    def start_values(self):
        return {"x_act": self.param["x_start"], "x": min(max(self.param["x_start"], 0), 1)}

    def equations(self):
        med = medium(self.medium)
        i, a, b = self.inlet, self.out_a, self.out_b
        Xi, Ti = inStream(i.Xi_outflow), inStream(i.T_outflow)
        Xa, Ta = inStream(a.Xi_outflow), inStream(a.T_outflow)
        Xb, Tb = inStream(b.Xi_outflow), inStream(b.T_outflow)

        def flow(CdA, pu, Tu, Xu, pd, Td, Xd):  # noqa: ANN001, ANN202
            return two_way(CdA, pu, Tu, med.R(Xu, Tu), med.gamma(Tu, Xu), pd, Td,
                           med.R(Xd, Td), med.gamma(Td, Xd), self.dp_small)

        m_ports = [self.m_a + self.m_b, -self.m_a, -self.m_b]
        h_mix = mixture(m_ports, [inStream(p_.h_outflow) for p_ in (i, a, b)])
        X_mix = mixture(m_ports, [Xi, Xa, Xb])
        T_mix = mixture(m_ports, [Ti, Ta, Tb])
        eqs = [
            *actuator_equations(self, self.command, self.x),
            eq(self.m_a, flow(self.Cd * (self.A * (1.0 - self.x) + self.A_leak),
                              i.p, Ti, Xi, a.p, Ta, Xa)),
            eq(self.m_b, flow(self.Cd * (self.A * self.x + self.A_leak),
                              i.p, Ti, Xi, b.p, Tb, Xb)),
            eq(i.m_flow, self.m_a + self.m_b),
            eq(a.m_flow, -self.m_a),
            eq(b.m_flow, -self.m_b),
        ]
        for port in (i, a, b):
            eqs += [eq(port.h_outflow, h_mix), eq(port.Xi_outflow, X_mix),
                    eq(port.T_outflow, T_mix)]
        return eqs


class HeatExchanger(PartialRestriction):
    """A gas-to-coolant heat exchanger without storage (intercooler, EGR cooler):
    effectiveness and a pressure drop of an orifice::

        T_out = T_in - eff (T_in - T_coolant)        (on the side the gas leaves)
        h_out = h(T_out, X),  m_flow = two_way(Cd A, ...)
        Q_flow = -(enthalpy carried in through port_a and port_b)   (heat into the gas,
                 = m_flow (h_out - h_in) away from zero flow; negative when cooling)
        der(Q) = Q_flow     (the duty, an energy account)

    The effectiveness is the epsilon of the epsilon-NTU method (Incropera, Fundamentals of
    Heat and Mass Transfer, Ch. 11), taken constant. T_coolant is an input (the
    intercooler set-point of an operating point).

    Parameters:
        A [m^2]: flow area of the equivalent orifice (sets the pressure drop); Cd = 0.8
        eff [1] = 0.8: effectiveness
    """

    A = Parameter("m^2", description="equivalent orifice area", min=0.0, min_inclusive=False)
    Cd = Parameter("1", 0.8, "discharge coefficient", min=0.0, max=1.0)
    eff = Parameter("1", 0.8, "effectiveness", min=0.0, max=1.0)
    T_coolant = RealInput("K", "coolant (set-point) temperature", default=313.15)
    Q_flow = Variable("W", description="heat into the gas", nominal=1e3)
    Q = Variable("J", description="heat into the gas since the start (account)",
                 nominal=100.0)

    def equations(self):
        med = medium(self.medium)
        a, b = self.port_a, self.port_b
        Ta, Tb = inStream(a.T_outflow), inStream(b.T_outflow)
        Xa, Xb = inStream(a.Xi_outflow), inStream(b.Xi_outflow)
        Tb_out = Ta - self.eff * (Ta - self.T_coolant)    # gas leaving through port_b
        Ta_out = Tb - self.eff * (Tb - self.T_coolant)    # gas leaving through port_a
        hb_out, ha_out = med.h(Tb_out, Xa), med.h(Ta_out, Xb)
        H_in = (stream_flow(a.m_flow, inStream(a.h_outflow), ha_out)
                + stream_flow(b.m_flow, inStream(b.h_outflow), hb_out))
        return [
            eq(a.m_flow, self.m_flow), eq(b.m_flow, -self.m_flow),
            eq(b.h_outflow, hb_out), eq(a.h_outflow, ha_out),
            eq(b.Xi_outflow, Xa), eq(a.Xi_outflow, Xb),
            eq(b.T_outflow, Tb_out), eq(a.T_outflow, Ta_out),
            eq(self.m_flow, two_way(self.Cd * self.A, a.p, Ta, med.R(Xa, Ta),
                                    med.gamma(Ta, Xa), b.p, Tb, med.R(Xb, Tb),
                                    med.gamma(Tb, Xb), self.dp_small)),
            eq(self.Q_flow, -H_in),
            eq(der(self.Q), self.Q_flow),
        ]


class ElectricSupercharger(PartialRestriction):
    """A 48V electric supercharger: a centrifugal compressor driven by an electric motor
    at a commanded speed, with a parametric map.

    Map (speed N, corrected flow m_c = m sqrt(T_in/T_ref)/(p_in/p_ref)), fan laws::

        PR_0(N) = 1 + (PR_max - 1) (N/N_max)^2           pressure ratio at zero flow
        m_choke(N) = m_max N/N_max                        corrected flow at PR = 1
        PR(N, m_c) = 1 + (PR_0 - 1) (1 - (m_c/m_choke)^2)  a speed line (a parabola)
        eta(N, m_c) = eta_max (1 - k_eta ((m_c/m_choke - x_best)^2 + 0.3 (1 - N/N_max)^2))

    solved for the flow from the pressure ratio the netlist imposes (the speed line is
    inverted: m_c = m_choke sqrt(1 - (PR - 1)/(PR_0 - 1)), extended smoothly for PR > PR_0
    as back flow and for PR < 1 as a restriction). Outlet temperature from the isentropic
    efficiency, electric power from the motor efficiency::

        T_out = T_in (1 + (PR^((g-1)/g) - 1)/eta)
        P_shaft = -(enthalpy carried in through port_a and port_b)  (= m (h_out - h_in)
                  in forward flow; back flow passes without work)
        P_el = P_shaft / eta_motor,  der(W_shaft) = P_shaft   (an energy account)

    Surge is where the speed line's slope vanishes; here reported as the margin
    m_c/m_choke (below x_surge = 0.25 the compressor is outside its map).
    A generic map of a small 48V e-supercharger (PR 1.6 at 70 000 rpm and zero flow,
    0.06 kg/s corrected at PR 1): unverified, to be replaced by a measured map.

    Parameters:
        N_max [rad/s] = 70000 rpm, PR_max [1] = 1.6, m_max [kg/s] = 0.06,
        eta_max [1] = 0.72, k_eta [1] = 1.2, x_best [1] = 0.6, x_surge [1] = 0.25,
        eta_motor [1] = 0.88, p_ref [Pa] = 1.01325 bar, T_ref [K] = 298.15
    Input: speed [rad/s] (commanded speed; the motor holds it)
    """

    N_max = Parameter("rad/s", 70000 * 2 * math.pi / 60, "maximum speed", min=0.0,
                      min_inclusive=False)
    PR_max = Parameter("1", 1.6, "pressure ratio at zero flow and maximum speed", min=1.0)
    m_max = Parameter("kg/s", 0.06, "corrected flow at PR 1 and maximum speed", min=0.0,
                      min_inclusive=False)
    eta_max = Parameter("1", 0.72, "best isentropic efficiency", min=0.0, max=1.0)
    k_eta = Parameter("1", 1.2, "fall of efficiency away from the best point", min=0.0)
    x_best = Parameter("1", 0.6, "m_c/m_choke of the best efficiency", min=0.0)
    x_surge = Parameter("1", 0.25, "m_c/m_choke below which the compressor surges",
                        min=0.0)
    eta_motor = Parameter("1", 0.88, "motor and inverter efficiency", min=0.0, max=1.0)
    p_ref = Parameter("Pa", 101325.0, "reference pressure of the corrected flow")
    T_ref = Parameter("K", 298.15, "reference temperature of the corrected flow")
    speed = RealInput("rad/s", "compressor speed")
    P_el = RealOutput("W", "electric power drawn")
    PR = Variable("1", 1.0, "pressure ratio port_b/port_a")
    m_corr = Variable("kg/s", description="corrected mass flow", nominal=0.05)
    eta = Variable("1", 0.7, "isentropic efficiency")
    T_out = Variable("K", 300.0, "outlet temperature")
    margin = Variable("1", description="m_c/m_choke (surge below x_surge)")
    P_shaft = Variable("W", description="shaft power into the gas", nominal=1e3)
    W_shaft = Variable("J", description="shaft work into the gas since the start (account)",
                       nominal=100.0)

    def equations(self):
        med = medium(self.medium)
        a, b = self.port_a, self.port_b
        Ta, Xa = inStream(a.T_outflow), inStream(a.Xi_outflow)
        n = fn.fmax(self.speed, 0 * self.speed) / self.N_max
        pr0 = 1.0 + (self.PR_max - 1.0) * n * n + 1e-4
        m_choke = self.m_max * n + _k(self.m_max, 1e-4, "kg/s")
        y = (self.PR - 1.0) / (pr0 - 1.0)            # 0 at PR 1, 1 at zero flow
        x = fn.reg_root(1.0 - y, 1e-3)                # m_c / m_choke, signed past PR_0
        g = med.gamma(Ta, Xa)
        eta = self.eta_max * fn.fmax(
            1.0 - self.k_eta * ((x - self.x_best) ** 2 + 0.3 * (1.0 - n) ** 2), 0.05)
        T_out = Ta * (1.0 + (fn.pos(self.PR, 1e-3) ** ((g - 1.0) / g) - 1.0) / eta)
        h_out = med.h(T_out, Xa)
        return [
            eq(a.m_flow, self.m_flow), eq(b.m_flow, -self.m_flow),
            eq(b.h_outflow, h_out), eq(a.h_outflow, inStream(b.h_outflow)),
            eq(b.Xi_outflow, Xa), eq(a.Xi_outflow, inStream(b.Xi_outflow)),
            eq(b.T_outflow, self.T_out), eq(a.T_outflow, inStream(b.T_outflow)),
            eq(self.PR, b.p / a.p),
            eq(self.margin, x),
            eq(self.m_corr, m_choke * x),
            eq(self.m_flow, self.m_corr * (a.p / self.p_ref) / fn.sqrt(Ta / self.T_ref)),
            eq(self.eta, eta),
            eq(self.T_out, T_out),
            eq(self.P_shaft, -(stream_flow(a.m_flow, inStream(a.h_outflow),
                                           inStream(b.h_outflow))
                               + stream_flow(b.m_flow, inStream(b.h_outflow), h_out))),
            eq(der(self.W_shaft), self.P_shaft),
            eq(self.P_el, self.P_shaft / self.eta_motor),
        ]
