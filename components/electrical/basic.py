"""Basic electrical components (Modelica.Electrical.Analog.Basic and Sources)."""

from __future__ import annotations

from .. import fn
from ..base import Component, Parameter, Pin, Port, Variable, der, eq


class Ground(Component):
    """Zero potential (Modelica.Electrical.Analog.Basic.Ground). Equation: ``p.v = 0``"""

    p = Port(Pin)

    def equations(self):
        return [eq(self.p.v, 0 * self.p.v)]


class Resistor(Component):
    """Ideal linear resistor. Equations: ``v = p.v - n.v = R i``, ``p.i = i = -n.i``"""

    R = Parameter("ohm", description="resistance", min=0.0)
    v = Variable("V", description="voltage drop")
    i = Variable("A", description="current from p to n")
    p = Port(Pin)
    n = Port(Pin)

    def equations(self):
        return [eq(self.v, self.p.v - self.n.v), eq(self.p.i, self.i),
                eq(self.n.i, -self.i), eq(self.v, self.R * self.i)]


class Battery(Component):
    """A 48V battery: open-circuit voltage against state of charge and an internal
    resistance (an Rint equivalent circuit, e.g. Plett, Battery Management Systems, 2015)::

        v = p.v - n.v = OCV(SOC) - R_i i,   i = -p.i  (discharge current)
        der(SOC) = -i / Q,   n.i = -p.i

    OCV by linear interpolation in a table. Defaults: a 48V Li-ion pack of 10 Ah,
    OCV 42-52 V, R_i 20 mOhm (typical of 48V mild-hybrid packs; unverified).

    Parameters:
        Q [A*h] = 10: capacity; R_i [Ohm] = 0.02; SOC_start [1] = 0.6
        SOC_grid [1], OCV_table [V]: the open-circuit voltage curve
    """

    Q = Parameter("A*h", 10.0, "capacity", min=0.0, min_inclusive=False)
    R_i = Parameter("ohm", 0.02, "internal resistance", min=0.0)
    SOC_start = Parameter("1", 0.6, "state of charge at the start", min=0.0, max=1.0)
    SOC_grid = Parameter("1", [0.0, 0.2, 0.5, 0.8, 1.0], "state of charge breakpoints",
                         kind="array", structural=True)
    OCV_table = Parameter("V", [42.0, 46.0, 48.0, 50.0, 52.0], "open-circuit voltage",
                          kind="array")
    SOC = Variable("1", 0.6, "state of charge")
    v = Variable("V", 48.0, "terminal voltage")
    i = Variable("A", description="discharge current")
    p = Port(Pin)
    n = Port(Pin)

    def start_values(self):
        return {"SOC": self.param["SOC_start"]}

    def equations(self):
        ocv = fn.interp(self.SOC, self.SOC_grid, self.OCV_table)
        return [eq(self.v, self.p.v - self.n.v), eq(self.i, -self.p.i),
                eq(self.n.i, -self.p.i), eq(self.v, ocv - self.R_i * self.i),
                eq(der(self.SOC), -self.i / self.Q)]
