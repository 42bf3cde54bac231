from cdasys.components.base import Component, Flange, Parameter, Port, Variable, der, eq


class RaisingInertia(Component):
    """An inertia whose equations() fails."""
    J = Parameter("kg*m^2", 1.0)
    phi = Variable("rad")
    w = Variable("rad/s")
    flange = Port(Flange)

    def equations(self):
        ratio = 1 / 0
        return [eq(self.flange.phi, self.phi), eq(der(self.phi), self.w),
                eq(self.J * der(self.w), ratio * self.flange.tau)]
