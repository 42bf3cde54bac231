"""Signal sources (Modelica.Blocks.Sources)."""

from __future__ import annotations

import math

from .. import fn
from ..base import Component, Parameter, RealInput, RealOutput, TableInput, eq, time


class _Source(Component):
    abstract = True
    unit = Parameter(kind="str", default="1", description="unit of the output signal")
    y = RealOutput("@unit", "output signal")


class Constant(_Source):
    """Constant output (Modelica.Blocks.Sources.Constant).

    Equation: ``y = k``

    Parameters:
        k [unit]: the value
    """

    k = Parameter("@unit", description="constant output value")

    def equations(self):
        return [eq(self.y, self.k)]


class Step(_Source):
    """Step (Modelica.Blocks.Sources.Step).

    Equation: ``y = offset + (height if time >= start_time else 0)``; the simulator ends
    a segment at start_time so the integrator never steps across the jump.

    Parameters:
        height [unit] = 1, offset [unit] = 0, start_time [s] = 0
    """

    height = Parameter("@unit", 1.0, "height of the step")
    offset = Parameter("@unit", 0.0, "output before the step")
    start_time = Parameter("s", 0.0, "time of the step")

    def time_events(self):
        return [float(self.param["start_time"])]

    def equations(self):
        return [eq(self.y, self.offset + fn.if_else(time() >= self.start_time, self.height,
                                                    0 * self.height))]


class Ramp(_Source):
    """Ramp (Modelica.Blocks.Sources.Ramp): from offset to offset+height over duration.

    Equation: ``y = offset + height * clip((time - start_time)/duration, 0, 1)``

    Parameters:
        height [unit] = 1, duration [s] (> 0) = 1, offset [unit] = 0, start_time [s] = 0
    """

    height = Parameter("@unit", 1.0, "height of the ramp")
    duration = Parameter("s", 1.0, "duration of the ramp", min=0.0, min_inclusive=False)
    offset = Parameter("@unit", 0.0, "output before the ramp")
    start_time = Parameter("s", 0.0, "start of the ramp")

    def time_events(self):
        t0 = float(self.param["start_time"])
        return [t0, t0 + float(self.param["duration"])]

    def equations(self):
        frac = fn.clip((time() - self.start_time) / self.duration, 0.0, 1.0)
        return [eq(self.y, self.offset + self.height * frac)]


class Sine(_Source):
    """Sine wave (Modelica.Blocks.Sources.Sine).

    Equation: ``y = offset + amplitude * sin(2 pi f (time - start_time) + phase)`` after
    start_time, offset before.

    Parameters:
        amplitude [unit] = 1, f [Hz] = 1, phase [rad] = 0, offset [unit] = 0,
        start_time [s] = 0
    """

    amplitude = Parameter("@unit", 1.0, "amplitude")
    f = Parameter("Hz", 1.0, "frequency")
    phase = Parameter("rad", 0.0, "phase")
    offset = Parameter("@unit", 0.0, "offset")
    start_time = Parameter("s", 0.0, "start time")

    def equations(self):
        arg = 2 * math.pi * self.f * (time() - self.start_time) + self.phase
        on = fn.if_else(time() >= self.start_time, self.amplitude * fn.sin(arg),
                        0 * self.amplitude)
        return [eq(self.y, self.offset + on)]


class TimeTable(_Source):
    """Output interpolated linearly in a table over time (Modelica.Blocks.Sources.TimeTable),
    held constant outside the table.

    Parameters:
        times [s]: strictly increasing breakpoints
        values [unit]: output at the breakpoints
    """

    times = Parameter("s", kind="array", structural=True, description="breakpoints")
    values = Parameter("@unit", kind="array", description="values at the breakpoints")

    def check_parameters(self):
        import numpy as np
        t = np.asarray(self.param["times"])
        if t.size != np.size(self.param["values"]) or np.any(np.diff(t) <= 0):
            raise ValueError("times must increase strictly and have one value each")

    def equations(self):
        return [eq(self.y, fn.interp(time(), self.times, self.values))]


class ProfileSource(_Source):
    """Plays a profile over crank angle written by a sampled block (a TableOutput),
    optionally `delay` seconds late (a dead time: the profile is read at the angle the
    crank had `delay` ago, exact for a profile over crank angle at the current speed).

    Equation: ``y = interp(wrap(angle - w delay - angle0, period), grid, table)``; the
    table holds values at k*period/n, k = 0..n-1, and wraps.

    Parameters:
        n [1] = 1440: number of values in the table
        period [rad] = 720 deg: the angle the table spans (one engine cycle)
        angle0 [rad] = 0: angle of the first value
        delay [s] = 0: dead time (input w, the crank speed, needed when > 0)
    """

    n = Parameter(kind="int", default=1440, description="number of table values")
    period = Parameter("rad", 4 * math.pi, "angle spanned by the table", structural=True)
    angle0 = Parameter("rad", 0.0, "angle of the first table value", structural=True)
    delay = Parameter("s", 0.0, "dead time of the profile", min=0.0)
    table = TableInput("@unit", size="n", description="the profile, from a sampled block")
    angle = RealInput("rad", "the crank angle")
    w = RealInput("rad/s", "the crank speed (for a delay)", default=0.0)

    def equations(self):
        import numpy as np
        n, per = int(self.n), float(self.period)
        grid = np.arange(n + 1) * per / n
        vals = fn.vertcat(*[self.table[i] for i in range(n)], self.table[0]) \
            if fn.is_symbolic(self.table) else np.append(self.table, self.table[0])
        x = fn.wrap(self.angle - self.w * self.delay - self.angle0, per)
        return [eq(self.y, fn.interp(x, grid, vals))]
