"""Rotational components: Fixed, Inertia, Spring, Damper, SpringDamper, IdealGear."""

from __future__ import annotations

from ..base import Component, Flange, Parameter, Port, Variable, der, eq
from .interfaces import PartialCompliant, PartialCompliantWithRelativeStates, PartialTwoFlanges


class Fixed(Component):
    """A flange fixed in the housing at a given angle.

    Equations: ``flange.phi = phi0``

    Parameters:
        phi0 [rad] = 0: fixed angle of the flange
    """

    phi0 = Parameter("rad", 0.0, "fixed offset angle of the housing")
    flange = Port(Flange, optional=False)

    def equations(self):
        return [eq(self.flange.phi, self.phi0)]


class Inertia(PartialTwoFlanges):
    """1D rotational component with inertia (Modelica.Mechanics.Rotational.Components.Inertia).

    Equations::

        phi = flange_a.phi = flange_b.phi
        w = der(phi)
        a = der(w)
        J * a = flange_a.tau + flange_b.tau

    Parameters:
        J [kg*m^2] (> 0): moment of inertia
    Variables (states): phi [rad], w [rad/s]; a [rad/s^2]
    """

    J = Parameter("kg*m^2", description="moment of inertia", min=0.0, min_inclusive=False)
    phi = Variable("rad", description="absolute rotation angle")
    w = Variable("rad/s", description="absolute angular velocity")
    a = Variable("rad/s^2", description="absolute angular acceleration")

    def equations(self):
        return [
            eq(self.flange_a.phi, self.phi),
            eq(self.flange_b.phi, self.phi),
            eq(der(self.phi), self.w),
            eq(der(self.w), self.a),
            eq(self.J * self.a, self.flange_a.tau + self.flange_b.tau),
        ]


class Spring(PartialCompliant):
    """Linear 1D rotational spring (Modelica...Components.Spring).

    Equation: ``tau = c * (phi_rel - phi_rel0)``

    Parameters:
        c [N*m/rad] (> 0): spring constant
        phi_rel0 [rad] = 0: unstretched spring angle
    """

    c = Parameter("N*m/rad", description="spring constant", min=0.0, min_inclusive=False)
    phi_rel0 = Parameter("rad", 0.0, "unstretched spring angle")

    def equations(self):
        return [*self.compliant_equations(),
                eq(self.tau, self.c * (self.phi_rel - self.phi_rel0))]


class Damper(PartialCompliantWithRelativeStates):
    """Linear 1D rotational damper (Modelica...Components.Damper).

    Equation: ``tau = d * w_rel``, ``w_rel = der(phi_rel)``

    Parameters:
        d [N*m*s/rad] (>= 0): damping constant
    """

    d = Parameter("N*m*s/rad", description="damping constant", min=0.0)

    def equations(self):
        return [*self.compliant_equations(), eq(self.tau, self.d * self.w_rel)]


class SpringDamper(PartialCompliantWithRelativeStates):
    """Linear spring and linear damper in parallel (Modelica...Components.SpringDamper).

    Equations::

        tau = c * (phi_rel - phi_rel0) + d * w_rel
        w_rel = der(phi_rel)

    Parameters:
        c [N*m/rad] (> 0): spring constant
        d [N*m*s/rad] (>= 0): damping constant
        phi_rel0 [rad] = 0: unstretched spring angle
    """

    c = Parameter("N*m/rad", description="spring constant", min=0.0, min_inclusive=False)
    d = Parameter("N*m*s/rad", description="damping constant", min=0.0)
    phi_rel0 = Parameter("rad", 0.0, "unstretched spring angle")

    def equations(self):
        return [*self.compliant_equations(),
                eq(self.tau, self.c * (self.phi_rel - self.phi_rel0) + self.d * self.w_rel)]


class IdealGear(PartialTwoFlanges):
    """Ideal gear without inertia, housing fixed (Modelica...Components.IdealGear).

    Equations::

        flange_a.phi = ratio * flange_b.phi
        0 = ratio * flange_a.tau + flange_b.tau

    Parameters:
        ratio [1]: transmission ratio (flange_a.phi / flange_b.phi)
    """

    ratio = Parameter("1", description="transmission ratio (flange_a.phi/flange_b.phi)")

    def equations(self):
        return [
            eq(self.flange_a.phi, self.ratio * self.flange_b.phi),
            eq(0, self.ratio * self.flange_a.tau + self.flange_b.tau),
        ]
