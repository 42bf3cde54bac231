"""A closed end for a fluid port, and a pressure sensor."""

from __future__ import annotations

from ..base import Component, FluidPort, Port, RealOutput, eq, inStream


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
