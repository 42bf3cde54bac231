"""Fluid boundary conditions."""

from __future__ import annotations

from ..base import (
    Component,
    FluidPort,
    Parameter,
    Port,
    RealInput,
    Variable,
    der,
    eq,
    inStream,
)
from .media import MEDIA_NAMES, medium
from .streams import stream_flow


class Ambient(Component):
    """Infinite reservoir at fixed pressure, temperature and composition
    (Modelica.Fluid.Sources.Boundary_pT) with nPorts ports.

    Equations: ``ports[i].p = p``, ``ports[i].h_outflow = h(T, Xi)``,
    ``ports[i].Xi_outflow = Xi``, and the accounts of what it delivers into the system
    (net, negative where the system returns more), with the exact inflow/outflow split of
    `streams.py`::

        der(m_out)   = -sum_i m_flow_i
        der(mXi_out) = -sum_i [m_in,i inStream(Xi_i) + m_out,i Xi]
        der(H_out)   = -sum_i [m_in,i inStream(h_i) + m_out,i h(T, Xi)]   (absolute)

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
    mXi_out = Variable("kg", description="net fuel and burned gas delivered (account)",
                       size=2, nominal=1e-4)
    H_out = Variable("J", description="net enthalpy delivered, absolute (account)",
                     nominal=100.0)

    def equations(self):
        med = medium(self.medium)
        h = med.h(self.T, self.Xi)
        eqs = []
        net = 0 * self.ports[0].m_flow
        net_X = 0 * self.ports[0].m_flow * self.Xi
        net_H = 0 * self.ports[0].m_flow * h
        for port in self.ports:
            eqs += [eq(port.p, self.p), eq(port.h_outflow, h), eq(port.Xi_outflow, self.Xi),
                    eq(port.T_outflow, self.T)]
            net = net - port.m_flow
            net_X = net_X - stream_flow(port.m_flow, inStream(port.Xi_outflow), self.Xi)
            net_H = net_H - stream_flow(port.m_flow, inStream(port.h_outflow), h)
        eqs += [eq(der(self.m_out), net), eq(der(self.mXi_out), net_X),
                eq(der(self.H_out), net_H)]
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
