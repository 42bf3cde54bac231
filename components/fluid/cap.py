"""A closed end for a fluid port, and a pressure sensor."""

from __future__ import annotations

from ..base import Component, FluidPort, Parameter, Port, RealOutput, Variable, der, eq, inStream


class Cap(Component):
    """Closes a fluid port: no flow; what would leave is what arrives.

    Equations: ``port.m_flow = 0``, ``port.h_outflow = inStream(port.h_outflow)``,
    ``port.Xi_outflow = inStream(port.Xi_outflow)``
    """

    port = Port(FluidPort)

    def equations(self):
        return [eq(self.port.m_flow, 0 * self.port.m_flow),
                eq(self.port.h_outflow, inStream(self.port.h_outflow)),
                eq(self.port.Xi_outflow, inStream(self.port.Xi_outflow)),
                eq(self.port.T_outflow, inStream(self.port.T_outflow))]


class PressureSensor(Component):
    """Ideal pressure sensor on a fluid port (no flow).

    Equations: ``p = port.p``, ``port.m_flow = 0``, and the streams pass unchanged.
    """

    p = RealOutput("Pa", "pressure at the port")
    port = Port(FluidPort)

    def equations(self):
        return [eq(self.p, self.port.p), eq(self.port.m_flow, 0 * self.port.m_flow),
                eq(self.port.h_outflow, inStream(self.port.h_outflow)),
                eq(self.port.Xi_outflow, inStream(self.port.Xi_outflow)),
                eq(self.port.T_outflow, inStream(self.port.T_outflow))]


class MassFlowSensor(Component):
    """Ideal mass flow sensor between two fluid ports (no pressure drop, no storage),
    with the totals that passed (integrals, for mass, species and energy balances).

    Equations: ``m_flow = port_a.m_flow``, ``port_a.m_flow + port_b.m_flow = 0``,
    ``port_a.p = port_b.p``, the streams pass unchanged both ways, and the totals from
    port_a to port_b of mass, of fuel and burned gas, and of enthalpy (absolute)::

        der(m_total) = m_flow
        der(mXi_total) = m_in inStream(port_a.Xi) + m_out inStream(port_b.Xi)
        der(H_total) = m_in inStream(port_a.h) + m_out inStream(port_b.h)

    with the exact inflow/outflow split of `streams.py` at port_a (what the neighbours
    count as passing).

    exact = true keeps the totals in the integrator's Newton system (not quadratures), so
    that a group of volumes metered by sensors balances them to round-off at any
    tolerance (`Component.exact_accounts`; the CDA loop's meters).
    """

    exact = Parameter(kind="bool", default=False,
                      description="totals exact against the states (Newton system)")

    m_flow = RealOutput("kg/s", "mass flow from port_a to port_b")
    m_total = Variable("kg", description="mass passed from port_a to port_b", nominal=1e-3)
    mXi_total = Variable("kg", description="fuel and burned gas passed", size=2,
                         nominal=1e-4)
    H_total = Variable("J", description="enthalpy passed (absolute)", nominal=100.0)
    port_a = Port(FluidPort)
    port_b = Port(FluidPort)

    def exact_accounts(self) -> list[str]:
        return ["m_total", "mXi_total", "H_total"] if self.param["exact"] else []

    def equations(self):
        from .streams import stream_flow
        a, b = self.port_a, self.port_b
        return [eq(self.m_flow, a.m_flow), eq(a.m_flow + b.m_flow, 0 * a.m_flow),
                eq(der(self.m_total), self.m_flow),
                eq(der(self.mXi_total), stream_flow(a.m_flow, inStream(a.Xi_outflow),
                                                    inStream(b.Xi_outflow))),
                eq(der(self.H_total), stream_flow(a.m_flow, inStream(a.h_outflow),
                                                  inStream(b.h_outflow))),
                eq(a.p, b.p),
                eq(a.h_outflow, inStream(b.h_outflow)), eq(b.h_outflow, inStream(a.h_outflow)),
                eq(a.Xi_outflow, inStream(b.Xi_outflow)),
                eq(b.Xi_outflow, inStream(a.Xi_outflow)),
                eq(a.T_outflow, inStream(b.T_outflow)), eq(b.T_outflow, inStream(a.T_outflow))]
