"""Flow restrictions: orifice (fixed area)."""

from __future__ import annotations

from typing import Any

from ..base import Component, FluidPort, Parameter, Port, Variable, eq, inStream
from .flow import DP_SMALL, two_way
from .media import MEDIA_NAMES, medium


class PartialRestriction(Component):
    """Two fluid ports, no storage: mass and stream quantities pass through unchanged
    (isenthalpic), the mass flow m_flow from port_a to port_b follows from the pressures.

    Equations::

        port_a.m_flow = m_flow,  port_b.m_flow = -m_flow
        port_a.h_outflow = inStream(port_b.h_outflow)  (and Xi, T, and the other way)
    """

    abstract = True
    medium = Parameter(kind="str", default="engine_gas", choices=MEDIA_NAMES,
                       description="gas medium")
    dp_small = Parameter("Pa", DP_SMALL, "pressure difference below which the flow law is "
                         "regularised (linear in dp)", min=0.0, min_inclusive=False)
    m_flow = Variable("kg/s", description="mass flow from port_a to port_b", nominal=0.01)
    port_a = Port(FluidPort)
    port_b = Port(FluidPort)

    def restriction_equations(self) -> list[Any]:
        return [
            eq(self.port_a.m_flow, self.m_flow),
            eq(self.port_b.m_flow, -self.m_flow),
            eq(self.port_a.h_outflow, inStream(self.port_b.h_outflow)),
            eq(self.port_b.h_outflow, inStream(self.port_a.h_outflow)),
            eq(self.port_a.Xi_outflow, inStream(self.port_b.Xi_outflow)),
            eq(self.port_b.Xi_outflow, inStream(self.port_a.Xi_outflow)),
            eq(self.port_a.T_outflow, inStream(self.port_b.T_outflow)),
            eq(self.port_b.T_outflow, inStream(self.port_a.T_outflow)),
        ]

    def flow(self, CdA: Any) -> Any:
        """Compressible two-way flow for an effective area CdA, from the port states."""
        med = medium(self.medium)
        Xa, Xb = inStream(self.port_a.Xi_outflow), inStream(self.port_b.Xi_outflow)
        Ta, Tb = inStream(self.port_a.T_outflow), inStream(self.port_b.T_outflow)
        return two_way(CdA, self.port_a.p, Ta, med.R(Xa, Ta), med.gamma(Ta, Xa),
                       self.port_b.p, Tb, med.R(Xb, Tb), med.gamma(Tb, Xb), self.dp_small)


class Orifice(PartialRestriction):
    """Sharp-edged orifice with compressible, possibly choked flow in both directions.

    Equation: ``m_flow = two_way(Cd*A, ...)`` (`cdasys.components.fluid.flow`: isentropic
    nozzle, Heywood 1988 App. C, smooth through zero flow).

    Parameters:
        A [m^2] (> 0): geometric area
        Cd [1] = 0.61: discharge coefficient (sharp-edged orifice, ISO 5167 order)
        medium = "engine_gas", dp_small [Pa] = 100 (`flow.py`)
    """

    A = Parameter("m^2", description="geometric flow area", min=0.0, min_inclusive=False)
    Cd = Parameter("1", 0.61, "discharge coefficient", min=0.0, max=1.0)

    def equations(self):
        return [*self.restriction_equations(), eq(self.m_flow, self.flow(self.Cd * self.A))]
