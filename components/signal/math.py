"""Math blocks (Modelica.Blocks.Math)."""

from __future__ import annotations

from ..base import Component, Parameter, RealInput, RealOutput, eq


class Gain(Component):
    """Output the input times a gain (Modelica.Blocks.Math.Gain).

    Equation: ``y = k * u``

    Parameters:
        k [y_unit/u_unit]: gain
    """

    u_unit = Parameter(kind="str", default="1", description="unit of the input")
    y_unit = Parameter(kind="str", default="1", description="unit of the output")
    k = Parameter("@y_unit/@u_unit", 1.0, "gain")
    u = RealInput("@u_unit", "input")
    y = RealOutput("@y_unit", "output")

    def equations(self):
        return [eq(self.y, self.k * self.u)]


class Add(Component):
    """Weighted sum of two inputs (Modelica.Blocks.Math.Add).

    Equation: ``y = k1 * u1 + k2 * u2``
    """

    unit = Parameter(kind="str", default="1", description="unit of the signals")
    k1 = Parameter("1", 1.0, "gain of u1")
    k2 = Parameter("1", 1.0, "gain of u2")
    u1 = RealInput("@unit", "first input")
    u2 = RealInput("@unit", "second input")
    y = RealOutput("@unit", "output")

    def equations(self):
        return [eq(self.y, self.k1 * self.u1 + self.k2 * self.u2)]


class Feedback(Component):
    """Difference of a command and a feedback (Modelica.Blocks.Math.Feedback).

    Equation: ``y = u1 - u2``
    """

    unit = Parameter(kind="str", default="1", description="unit of the signals")
    u1 = RealInput("@unit", "commanded input")
    u2 = RealInput("@unit", "feedback input")
    y = RealOutput("@unit", "difference")

    def equations(self):
        return [eq(self.y, self.u1 - self.u2)]
