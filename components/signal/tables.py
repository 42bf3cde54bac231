"""Lookup tables (Modelica.Blocks.Tables): linear interpolation, held at the ends."""

from __future__ import annotations

import numpy as np

from .. import fn
from ..base import Component, Parameter, RealInput, RealOutput, eq


class LookupTable(Component):
    """One-dimensional table y = f(u) (Modelica.Blocks.Tables.CombiTable1Ds with linear
    interpolation and constant extrapolation).

    Equation: ``y = interp(u, x, values)``; the table values are tunable parameters.

    Parameters:
        x [u_unit]: strictly increasing breakpoints of the input
        values [y_unit]: outputs at the breakpoints
    """

    u_unit = Parameter(kind="str", default="1", description="unit of the input")
    y_unit = Parameter(kind="str", default="1", description="unit of the output")
    x = Parameter("@u_unit", kind="array", structural=True, description="breakpoints")
    values = Parameter("@y_unit", kind="array", description="table values")
    u = RealInput("@u_unit", "table input")
    y = RealOutput("@y_unit", "table output")

    def check_parameters(self):
        x = np.asarray(self.param["x"])
        if x.size < 2 or np.any(np.diff(x) <= 0):
            raise ValueError("x must hold at least two strictly increasing breakpoints")
        if np.size(self.param["values"]) != x.size:
            raise ValueError(f"values has {np.size(self.param['values'])} entries for "
                             f"{x.size} breakpoints")

    def equations(self):
        return [eq(self.y, fn.interp(self.u, self.x, self.values))]


def bilinear(u1, u2, x1, x2, values):  # noqa: ANN001 - symbolic or pint
    """Bilinear interpolation on a rectangular grid, clamped at its edges. `values` is the
    flattened table, row-major (values[i*len(x2) + j] at x1[i], x2[j])."""
    n1 = np.size(getattr(x1, "magnitude", x1))
    n2 = np.size(getattr(x2, "magnitude", x2))
    # interpolate along x2 for every row, then along x1 (the breakpoints keep their
    # units: interp checks them against the inputs')
    rows = []
    for i in range(n1):
        rows.append(fn.interp(u2, x2, values[i * n2:(i + 1) * n2]))
    col = fn.vertcat(*rows)
    return fn.interp(u1, x1, col)


class LookupTable2D(Component):
    """Two-dimensional table y = f(u1, u2) on a rectangular grid (CombiTable2Ds, bilinear
    interpolation, constant extrapolation).

    Parameters:
        x1 [u1_unit], x2 [u2_unit]: increasing breakpoints
        values [y_unit]: len(x1)*len(x2) values, row-major (one row per x1 breakpoint)
    """

    u1_unit = Parameter(kind="str", default="1", description="unit of input 1")
    u2_unit = Parameter(kind="str", default="1", description="unit of input 2")
    y_unit = Parameter(kind="str", default="1", description="unit of the output")
    x1 = Parameter("@u1_unit", kind="array", structural=True, description="breakpoints of u1")
    x2 = Parameter("@u2_unit", kind="array", structural=True, description="breakpoints of u2")
    values = Parameter("@y_unit", kind="array", description="table values, row-major")
    u1 = RealInput("@u1_unit", "first input")
    u2 = RealInput("@u2_unit", "second input")
    y = RealOutput("@y_unit", "table output")

    def check_parameters(self):
        n = np.size(self.param["x1"]) * np.size(self.param["x2"])
        if np.size(self.param["values"]) != n:
            raise ValueError(f"values must hold len(x1)*len(x2) = {n} entries")

    def equations(self):
        return [eq(self.y, bilinear(self.u1, self.u2, self.x1, self.x2, self.values))]
