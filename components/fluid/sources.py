"""Fluid boundary conditions."""

from __future__ import annotations

from ..base import Component, FluidPort, Parameter, Port, RealInput, Variable, der, eq
from .media import MEDIA_NAMES, medium


class Ambient(Component):
    """Infinite reservoir at fixed pressure, temperature and composition
    (Modelica.Fluid.Sources.Boundary_pT) with nPorts ports.

    Equations: ``ports[i].p = p``, ``ports[i].h_outflow = h(T, Xi)``,
    ``ports[i].Xi_outflow = Xi``, ``der(m_out) = -sum_i ports[i].m_flow``

    Parameters:
        p [Pa] = 1.01325 bar, T [K] = 298.15, Xi [1] = (0, 0): state of the reservoir
        nPorts [1]: number of ports (from the netlist if not given)
        medium = "engine_gas"
    """

    p = Parameter("Pa", 101325.0, "pressure", min=0.0, min_inclusive=False)
    T = Parameter("K", 298.15, "temperature", min=0.0, min_inclusive=False)
    Xi = Parameter("1", [0.0, 0.0], "(fuel, burned gas) mass fractions", kind="array",
                   structural=True)
    nPorts = Parameter(kind="int", default=1, description="number of fluid ports")
    medium = Parameter(kind="str", default="engine_gas", choices=MEDIA_NAMES,
                       description="gas medium")
    ports = Port(FluidPort, size="nPorts")
    m_out = Variable("kg", description="net mass delivered into the system since the "
                     "start (a mass balance account)", nominal=1e-3)

    def equations(self):
        med = medium(self.medium)
        h = med.h(self.T, self.Xi)
        eqs = []
        net = 0 * self.ports[0].m_flow
        for port in self.ports:
            eqs += [eq(port.p, self.p), eq(port.h_outflow, h), eq(port.Xi_outflow, self.Xi),
                    eq(port.T_outflow, self.T)]
            net = net - port.m_flow
        eqs.append(eq(der(self.m_out), net))
        return eqs


class PressureSource(Component):
    """A reservoir whose pressure follows an input signal (Boundary_pT with p_in)."""

    T = Parameter("K", 298.15, "temperature", min=0.0, min_inclusive=False)
    Xi = Parameter("1", [0.0, 0.0], "(fuel, burned gas) mass fractions", kind="array",
                   structural=True)
    medium = Parameter(kind="str", default="engine_gas", choices=MEDIA_NAMES,
                       description="gas medium")
    p_in = RealInput("Pa", "pressure")
    port = Port(FluidPort)

    def equations(self):
        med = medium(self.medium)
        return [eq(self.port.p, self.p_in), eq(self.port.h_outflow, med.h(self.T, self.Xi)),
                eq(self.port.Xi_outflow, self.Xi), eq(self.port.T_outflow, self.T)]
