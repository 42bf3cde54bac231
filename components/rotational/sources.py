"""Rotational sources: torque and speed, prescribed by a signal or constant.

Each acts against a fixed housing (no support flange)."""

from __future__ import annotations

from ..base import Component, Flange, Parameter, Port, RealInput, Variable, der, eq


class Torque(Component):
    """Input signal acting as external torque on a flange (Modelica...Sources.Torque).

    Equation: ``flange.tau = -tau`` (tau accelerates the flange in positive direction)
    """

    tau = RealInput("N*m", "driving torque")
    flange = Port(Flange, optional=False)

    def equations(self):
        return [eq(self.flange.tau, -self.tau)]


class ConstantTorque(Component):
    """Constant torque acting on a flange (Modelica...Sources.ConstantTorque).

    Equations: ``tau = tau_constant``, ``flange.tau = -tau``

    Parameters:
        tau_constant [N*m]: the torque, positive accelerating
    """

    tau_constant = Parameter("N*m", description="constant driving torque")
    tau = Variable("N*m", description="driving torque")
    flange = Port(Flange, optional=False)

    def equations(self):
        return [eq(self.tau, self.tau_constant), eq(self.flange.tau, -self.tau)]


class QuadraticSpeedDependentTorque(Component):
    """Load torque proportional to speed squared, opposing the rotation
    (Modelica...Sources.QuadraticSpeedDependentTorque).

    Equations: ``w = der(flange.phi)``, ``flange.tau = tau_nominal * w * |w| / w_nominal^2``
    (a braking load for tau_nominal < 0 is written with the sign of MSL: flange.tau =
    -tau, tau = tau_nominal*(w/w_nominal)^2 * sign(w); here tau_nominal > 0 brakes.)

    Parameters:
        tau_nominal [N*m]: load torque at w_nominal (positive: braking)
        w_nominal [rad/s] (> 0): speed at which the torque is tau_nominal
    """

    tau_nominal = Parameter("N*m", description="braking torque at w_nominal")
    w_nominal = Parameter("rad/s", description="nominal speed", min=0.0, min_inclusive=False)
    w = Variable("rad/s", description="speed of the flange")
    tau = Variable("N*m", description="braking torque")
    flange = Port(Flange, optional=False)

    def equations(self):
        from ..fn import smooth_abs
        return [
            eq(self.w, der(self.flange.phi)),
            eq(self.tau, self.tau_nominal * self.w * smooth_abs(self.w, 1e-3 * self.w_nominal)
               / self.w_nominal ** 2),
            eq(self.flange.tau, self.tau),
        ]


class Speed(Component):
    """Forced movement of a flange by a reference speed (Modelica...Sources.Speed).

    With exact = true the flange turns at w_ref exactly (the reference is differentiated
    where needed, index reduction); otherwise w follows w_ref through a first-order filter
    of critical frequency f_crit::

        w = der(phi),  phi = flange.phi
        exact:      w = w_ref
        not exact:  der(w) = (w_ref - w) * 2*pi*f_crit

    Parameters:
        exact [bool] = false
        f_crit [Hz] = 50: filter frequency when not exact
    """

    exact = Parameter(kind="bool", default=False, description="follow w_ref exactly")
    f_crit = Parameter("Hz", 50.0, "critical frequency of the filter", min=0.0,
                       min_inclusive=False)
    w_ref = RealInput("rad/s", "reference speed")
    phi = Variable("rad", description="rotation angle of the flange")
    w = Variable("rad/s", description="speed of the flange")
    flange = Port(Flange, optional=False)

    def equations(self):
        import math
        eqs = [eq(self.phi, self.flange.phi), eq(self.w, der(self.phi))]
        if self.exact:
            eqs.append(eq(self.w, self.w_ref))
        else:
            eqs.append(eq(der(self.w), (self.w_ref - self.w) * 2 * math.pi * self.f_crit))
        return eqs


class ConstantSpeed(Component):
    """A flange turned at constant speed (Modelica...Sources.ConstantSpeed).

    Equations: ``phi = flange.phi``, ``der(phi) = w_fixed``

    Parameters:
        w_fixed [rad/s]: the speed
    """

    w_fixed = Parameter("rad/s", description="fixed speed")
    phi = Variable("rad", description="rotation angle of the flange")
    flange = Port(Flange, optional=False)

    def equations(self):
        return [eq(self.phi, self.flange.phi), eq(der(self.phi), self.w_fixed)]
