"""Partial models of the rotational domain (Modelica.Mechanics.Rotational.Interfaces)."""

from __future__ import annotations

from ..base import Component, Flange, Port, Variable, der, eq


class PartialTwoFlanges(Component):
    """Two flanges, flange_a (left) and flange_b (right)."""

    abstract = True
    flange_a = Port(Flange, "left flange")
    flange_b = Port(Flange, "right flange")


class PartialCompliant(PartialTwoFlanges):
    """A compliant element between two flanges: the torque `tau` acts on flange_b and its
    reaction on flange_a.

    Equations::

        phi_rel = flange_b.phi - flange_a.phi
        flange_b.tau = tau
        flange_a.tau = -tau
    """

    abstract = True
    phi_rel = Variable("rad", description="relative rotation angle (flange_b - flange_a)")
    tau = Variable("N*m", description="torque between the flanges (= flange_b.tau)")

    def compliant_equations(self):
        return [
            eq(self.phi_rel, self.flange_b.phi - self.flange_a.phi),
            eq(self.flange_b.tau, self.tau),
            eq(self.flange_a.tau, -self.tau),
        ]


class PartialCompliantWithRelativeStates(PartialCompliant):
    """A compliant element whose relative angle and speed are states (w_rel = der(phi_rel))."""

    abstract = True
    w_rel = Variable("rad/s", description="relative angular velocity")

    def compliant_equations(self):
        return [*super().compliant_equations(), eq(self.w_rel, der(self.phi_rel))]
