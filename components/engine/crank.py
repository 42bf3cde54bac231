"""Crank train parts beyond the generic rotational library: Chen-Flynn friction."""

from __future__ import annotations

import math

from .. import fn
from ..base import Component, Flange, Parameter, Port, RealInput, Variable, der, eq
from .friction_model import CHEN_FLYNN


class ChenFlynnFriction(Component):
    """Engine friction as a mean effective pressure (Chen and Flynn, SAE 650733; paper
    Eq. 11-12), acting against the crank's rotation::

        FMEP = C0 + C1 PcylMax + C2 N + C3 N^2
        tau_f = FMEP n_c V_d / (2 pi n_r)          (n_r = 2 revolutions per cycle)
        flange.tau = tau_f tanh(w / w_small),  w = der(flange.phi)
        der(W_loss) = flange.tau w       (the work it takes from the crank, an account)

    PcylMax (the cycle's peak cylinder pressure) and N (the cycle's mean speed) are
    inputs, held from the last cycle by a CycleMonitor; the torque is a cycle mean
    (paper Eq. 12). The default coefficients (friction_model.CHEN_FLYNN) are the
    least-squares fit of this form to Sandoval and Heywood's friction model (SAE
    2003-01-0725) of the paper's engine over 1000-4000 rpm and intake pressures of
    0.3-1.0 bar (components/engine/friction_model.py): 0.549 bar + 0.00322 PcylMax +
    0.0965 bar N/(1000 rpm) + 0.0164 bar (N/(1000 rpm))^2, within 0.04 bar of the model
    there (0.74 bar at 1000 rpm and a 23 bar peak, 1.07 bar at 3000 rpm and 26 bar).

    Parameters:
        V_d [m^3]: engine displacement (all cylinders)
        C0 [Pa], C1 [1], C2 [Pa/(rad/s)], C3 [Pa/(rad/s)^2]
    """

    #: set from the netlist's engine: section (the cylinders' displacement) unless given
    engine_parameters = {"V_d": "displacement"}
    V_d = Parameter("m^3", description="engine displacement", min=0.0, min_inclusive=False)
    C0 = Parameter("Pa", CHEN_FLYNN[0], "constant friction MEP")
    C1 = Parameter("1", CHEN_FLYNN[1], "coefficient of the peak cylinder pressure")
    C2 = Parameter("Pa*s/rad", CHEN_FLYNN[2], "coefficient of speed")
    C3 = Parameter("Pa*s^2/rad^2", CHEN_FLYNN[3], "coefficient of speed squared")
    w_small = Parameter("rad/s", 1.0, "speed below which the friction fades to zero")
    PcylMax = RealInput("Pa", "peak cylinder pressure of the last cycle", default=20e5)
    N_mean = RealInput("rad/s", "mean crank speed of the last cycle", default=104.7)
    flange = Port(Flange, optional=False)
    FMEP = Variable("Pa", 0.75e5, "friction mean effective pressure", nominal=1e5)
    tau = Variable("N*m", description="friction torque (cycle mean)")
    w = Variable("rad/s", 100.0, "crank speed")
    W_loss = Variable("J", description="friction work taken from the crank (account)",
                      nominal=100.0)

    def equations(self):
        N = self.N_mean
        return [
            eq(self.FMEP, self.C0 + self.C1 * self.PcylMax + self.C2 * N + self.C3 * N * N),
            eq(self.tau, self.FMEP * self.V_d / (4 * math.pi)),
            eq(self.w, der(self.flange.phi)),
            eq(self.flange.tau, self.tau * fn.tanh(self.w / self.w_small)),
            eq(der(self.W_loss), self.flange.tau * self.w),
        ]
