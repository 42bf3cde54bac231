"""Rotational sensors (Modelica.Mechanics.Rotational.Sensors): ideal, massless, rigid."""

from __future__ import annotations

from ..base import Component, Flange, Port, RealOutput, Variable, der, eq
from .interfaces import PartialTwoFlanges


class TorqueSensor(PartialTwoFlanges):
    """Ideal sensor of the torque transmitted from flange_a to flange_b.

    Equations: ``flange_a.phi = flange_b.phi``, ``flange_b.tau = -flange_a.tau``,
    ``tau = flange_a.tau``, and the work passed, an energy account:
    ``der(W) = tau * der(flange_a.phi)``
    """

    tau = RealOutput("N*m", "torque in the shaft from flange_a to flange_b")
    W = Variable("J", description="work passed from flange_a to flange_b (account)",
                 nominal=100.0)

    def equations(self):
        return [
            eq(self.flange_a.phi, self.flange_b.phi),
            eq(self.flange_b.tau, -self.flange_a.tau),
            eq(self.tau, self.flange_a.tau),
            eq(der(self.W), self.tau * der(self.flange_a.phi)),
        ]


class PowerSensor(PartialTwoFlanges):
    """Ideal sensor of the power transmitted from flange_a to flange_b.

    Equations: as TorqueSensor, and ``power = flange_a.tau * der(flange_a.phi)``
    """

    power = RealOutput("W", "power transmitted from flange_a to flange_b")

    def equations(self):
        return [
            eq(self.flange_a.phi, self.flange_b.phi),
            eq(self.flange_b.tau, -self.flange_a.tau),
            eq(self.power, self.flange_a.tau * der(self.flange_a.phi)),
        ]


class SpeedSensor(Component):
    """Ideal sensor of the absolute angular velocity of a flange.

    Equations: ``w = der(flange.phi)``, ``flange.tau = 0``
    """

    w = RealOutput("rad/s", "absolute angular velocity of the flange")
    flange = Port(Flange, optional=False)

    def equations(self):
        return [eq(self.w, der(self.flange.phi)), eq(self.flange.tau, 0)]


class AngleSensor(Component):
    """Ideal sensor of the absolute angle of a flange.

    Equations: ``phi = flange.phi``, ``flange.tau = 0``
    """

    phi = RealOutput("rad", "absolute angle of the flange")
    flange = Port(Flange, optional=False)

    def equations(self):
        return [eq(self.phi, self.flange.phi), eq(self.flange.tau, 0)]
