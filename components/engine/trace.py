"""A cylinder whose pressure is a trace over the cycle: the engine side of a HIL-class
model (models/cda_fast.yaml), whose torque on the crank is the detailed cylinder's."""

from __future__ import annotations

import math

import numpy as np

from ..base import Component, Parameter, RealOutput, Variable, eq
from ..signal.sources import periodic_bspline
from . import geometry as geo

FOUR_PI = 4.0 * math.pi


class PressureTraceCylinder(geo.SliderCrank, Component):
    """A cylinder that replays a pressure trace over its cycle (a recorded or computed
    trace, e.g. the detailed Cylinder's converged cycle at an operating point:
    `python -m cdasys.systems.studies.hil_traces`), with the slider-crank geometry and crank
    torque of `Cylinder`.

    Equations (theta = flange.phi - theta_tdc the local crank angle, 0 at firing TDC)::

        p = S(wrap(theta, 720 deg) n / 720 deg)       S: the periodic cubic B-spline of
                                                      the trace (signal/sources.py)
        V = V_c + A_p s(theta)
        flange.tau = -((p - p_cc) A_p s'(theta) - m_rec omega^2 s' s'')

    Assumptions: the pressure is a function of the crank angle alone (no gas dynamics,
    no response to speed, load, spark or the MHSG): valid at the operating point of its
    trace, where the crank speed varies by about 1 % over a cycle. The trace holds n
    values at k 720 deg / n, k = 0..n-1, from firing TDC (n its length).

    Parameters:
        B [m] = 72 mm, S [m] = 97 mm, l_rod [m] = 152.2 mm, CR [1] = 12: geometry (the
        paper's engine, as Cylinder)
        theta_tdc [rad] = 0: crank angle of the cylinder's firing TDC
        p_cc [Pa] = 1 bar: crankcase pressure
        m_rec [kg] = 0.35: reciprocating mass (piston, pin, 1/3 of the rod)
        p_trace [Pa]: the pressure over the cycle from firing TDC, n values (n >= 2)
    """

    # structural: the trace is baked into the compiled function (a parameter array would
    # be copied into the interpolation at every right-hand-side call)
    p_trace = Parameter("Pa", kind="array", structural=True,
                        description="pressure over the cycle from firing TDC, n values at "
                        "k 720 deg / n (n its length)")

    p_cyl = RealOutput("Pa", "cylinder pressure (sensor)")

    p = Variable("Pa", 1e5, "pressure (the trace)", nominal=1e6)

    def check_parameters(self) -> None:
        t = np.asarray(self.param["p_trace"], dtype=float).ravel()
        if t.size < 2:
            raise ValueError(f"p_trace has {t.size} values: give at least 2, one per "
                             "720 deg / n from firing TDC")
        if np.any(t <= 0):
            raise ValueError("p_trace must be positive (absolute pressures)")

    def equations(self):
        n = int(np.size(getattr(self.p_trace, "magnitude", self.p_trace)))
        th = self.phi - self.theta_tdc
        s1 = geo.piston_velocity_factor(th, self.S, self.l_rod)
        s2 = geo.piston_acceleration_factor(th, self.S, self.l_rod)
        return self.crank_equations(th, s1, s2) + [
            eq(self.p, periodic_bspline(self.theta * (n / FOUR_PI), self.p_trace, n)),
            eq(self.p_cyl, self.p),
        ]
