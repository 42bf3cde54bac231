"""Stream quantities carried by a mass flow, split exactly into an inflow and an outflow part.

Modelica's stream connectors (Modelica Language Specification, ch. 15) carry with each
mass flow the specific enthalpy and composition of the gas *where it comes from*:
`inStream(h_outflow)` where the flow enters a component, the component's own outflow
value where it leaves. Near zero flow the two must blend smoothly. cdasys splits every
port's mass flow m (positive into the component) into a smooth inflow part and an
outflow part::

    m_in  = pos(m) = (m + q(m)) / 2,   q(m) = |m| for |m| >= eps,
                     eps (3/8 + 3/4 y^2 - 1/8 y^4) between (y = m/eps: C2, even)
    m_out = m - pos(m) = -pos(-m)

and a stream quantity s is carried at the rate ``m_in inStream(s) + m_out s_own``. Both
parts are exact outside the band |m| < eps (the split is C2 and uses no square root),
and because pos(m) - pos(-m) = m holds identically, what one side of a connection counts
as leaving is exactly what the other side counts as entering, at every flow, reversal
included.

A component without storage and with several ports (a junction, the three-way valve)
lets out at every port the mixture of the actual inflows through all its ports,
weighted by their inflow parts. With the same eps everywhere this mixing conserves mass,
species and energy exactly (sum m_in = sum -m_out since sum m = 0); away from zero flow
it is Modelica's "mixture of the inflows from the other ports".

Every component uses the one constant M_FLOW_SMALL, so that the split agrees on both
sides of each connection.
"""

from __future__ import annotations

from typing import Any

from .. import fn
from .media import _k

#: flow scale of the smooth inflow/outflow split [kg/s] (far below engine flows, 1e-2 kg/s)
M_FLOW_SMALL = 1e-6


def eps_like(m_flow: Any) -> Any:
    return _k(m_flow, M_FLOW_SMALL, "kg/s")


def inflow(m_flow: Any) -> Any:
    """The inflow part pos(m_flow) >= 0 of a port's mass flow (C2, exact for |m| >= eps,
    3 eps/16 at zero flow)."""
    e = eps_like(m_flow)
    y = fn.clip(m_flow / e, -1.0, 1.0)
    y2 = y * y
    q = fn.if_else(fn.abs_(m_flow) < e, e * (0.375 + y2 * (0.75 - 0.125 * y2)),
                   fn.abs_(m_flow))
    return 0.5 * (m_flow + q)


def stream_flow(m_flow: Any, instream: Any, own: Any) -> Any:
    """The rate at which a stream quantity enters through a port with mass flow m_flow
    (positive into the component): inflow part times inStream(), plus outflow part
    times the component's own outflow value."""
    m_in = inflow(m_flow)
    return m_in * instream + (m_flow - m_in) * own


def mixture(m_flows: list[Any], instreams: list[Any]) -> Any:
    """What a storage-free junction lets out: the mixture of the actual inflows through
    its ports (inflow parts as weights; their sum is > 0 at every flow, since the flows
    sum to zero and pos(0) = 3 eps/16)."""
    w = [inflow(m) for m in m_flows]
    num = w[0] * instreams[0]
    den = w[0]
    for wi, si in zip(w[1:], instreams[1:]):
        num = num + wi * si
        den = den + wi
    return num / den


__all__ = ["M_FLOW_SMALL", "inflow", "stream_flow", "mixture"]
