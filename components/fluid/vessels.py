"""Fluid volumes: 0D lumped gas storage with any number of ports."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import fn
from ..base import Component, FluidPort, HeatPort, Parameter, Port, Variable, der, eq, inStream
from .media import MEDIA_NAMES, fractions, medium


def actual_stream(m_flow: Any, instream: Any, own: Any, eps: Any) -> Any:
    """The stream quantity carried by m_flow (positive into the component): inStream for
    inflow, the component's own value for outflow, blended smoothly over |m_flow| < eps."""
    s = fn.step(m_flow, eps)
    return s * instream + (1.0 - s) * own


class Volume(Component):
    """A fixed 0D volume of ideal gas with nPorts fluid ports and an optional heat port
    (plenum, manifold, receiver).

    States: mass m, masses of fuel and burned gas mXi, temperature T. Equations::

        der(m)   = sum_i m_flow_i
        der(mXi) = sum_i m_flow_i * actualStream(Xi_i)
        m cv der(T) = sum_i m_flow_i actualStream(h_i) + Q_flow - sum_k u_k(T) der(m_k)
        p V = m R(Xi) T,   Xi = mXi / m
        ports[i].p = p, ports[i].h_outflow = h(T, Xi), ports[i].Xi_outflow = Xi

    The energy equation is the first law dU/dt = sum H + Q with U = sum_k m_k u_k(T),
    solved for der(T). Kinetic energy and pressure waves are neglected (0D).

    Parameters:
        V [m^3] (> 0): volume
        p_start [Pa] = 1 bar, T_start [K] = 293.15, Xi_start [1] = (0, 0): initial state
        nPorts [1]: number of ports (taken from the netlist's connections if not given)
        medium = "engine_gas": "engine_gas" or "air_const"
        m_flow_small [kg/s] = 1e-6: flow below which the stream direction blends
    """

    V = Parameter("m^3", description="volume", min=0.0, min_inclusive=False)
    p_start = Parameter("Pa", 1e5, "initial pressure", min=0.0, min_inclusive=False)
    T_start = Parameter("K", 293.15, "initial temperature", min=0.0, min_inclusive=False)
    Xi_start = Parameter("1", [0.0, 0.0], "initial (fuel, burned gas) mass fractions",
                         kind="array", structural=True)
    nPorts = Parameter(kind="int", default=1, description="number of fluid ports")
    medium = Parameter(kind="str", default="engine_gas", choices=MEDIA_NAMES,
                       description="gas medium")
    m_flow_small = Parameter("kg/s", 1e-6, "flow for the smooth change of stream direction")
    m = Variable("kg", description="gas mass", min=0.0)
    mXi = Variable("kg", description="masses of fuel vapour and burned gas", size=2)
    T = Variable("K", 293.15, "gas temperature", min=0.0)
    p = Variable("Pa", 1e5, "pressure", nominal=1e5, min=0.0)
    ports = Port(FluidPort, size="nPorts")
    heatPort = Port(HeatPort, "wall heat flow into the gas", optional=True)

    def start_values(self) -> dict[str, Any]:
        med = medium(self.param["medium"])
        Xi = np.asarray(self.param["Xi_start"], dtype=float)
        R = med.R(Xi)
        m = self.param["p_start"] * self.param["V"] / (R * self.param["T_start"])
        return {"m": m, "mXi": m * Xi, "T": self.param["T_start"], "p": self.param["p_start"]}

    def equations(self):
        med = medium(self.medium)
        Xi = self.mXi / self.m
        h = med.h(self.T, Xi)
        eqs = []
        dm = 0 * self.ports[0].m_flow
        dmXi = 0 * self.ports[0].m_flow * Xi
        H = 0 * self.ports[0].m_flow * h
        for port in self.ports:
            eqs += [eq(port.p, self.p), eq(port.h_outflow, h), eq(port.Xi_outflow, Xi),
                    eq(port.T_outflow, self.T)]
            mf = port.m_flow
            dm = dm + mf
            dmXi = dmXi + mf * actual_stream(mf, inStream(port.Xi_outflow), Xi,
                                             self.m_flow_small)
            H = H + mf * actual_stream(mf, inStream(port.h_outflow), h, self.m_flow_small)
        ua, uf, ub = med.u_lumps(self.T)
        dm_air = dm - dmXi[0] - dmXi[1]
        cv = med.cv(self.T, Xi)
        eqs += [
            eq(der(self.m), dm, "mass balance"),
            eq(der(self.mXi), dmXi, "fuel and burned gas balance"),
            eq(self.m * cv * der(self.T),
               H + self.heatPort.Q_flow - (ua * dm_air + uf * dmXi[0] + ub * dmXi[1]),
               "energy balance"),
            eq(self.p * self.V, self.m * med.R(Xi, self.T) * self.T, "ideal gas law"),
            eq(self.heatPort.T, self.T),
        ]
        return eqs


__all__ = ["Volume", "actual_stream", "fractions"]
