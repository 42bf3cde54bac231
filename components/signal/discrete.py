"""Sampled blocks (discrete controllers), called by the simulator at their sample instants.

Their code runs between integrator calls: at each instant a block reads its inputs (and
buffers of them over the interval just finished) and writes outputs that are held until
its next sample (zero-order hold)."""

from __future__ import annotations

import math

import numpy as np

from ..base import Parameter, RealInput, RealOutput, SampledBlock, TableOutput


class SampleHold(SampledBlock):
    """Sample and hold: y = u at each sample instant (zero-order hold).

    Parameters:
        period [time or angle]: sample period
    """

    unit = Parameter(kind="str", default="1", description="unit of the signal")
    u = RealInput("@unit", "sampled input")
    y = RealOutput("@unit", "held output")

    def update(self, t, inputs, buffers):
        return {"y": inputs["u"]}


class DiscretePI(SampledBlock):
    """Discrete PI controller, forward-Euler integral, with output limits and
    anti-windup by clamping.

    At sample k with period T::

        e_k = u_s - u_m
        I_k = I_{k-1} + e_k * T          (only while the output is not limited)
        y_k = clip(k * (e_k + I_k / Ti), y_min, y_max)

    Parameters:
        k [y_unit/u_unit]: proportional gain
        Ti [s] (> 0): integral time
        y_min, y_max [y_unit]: output limits (default: none)
        y_start [y_unit] = 0: output before the first sample
        period [time]: sample period
    """

    u_unit = Parameter(kind="str", default="1", description="unit of set-point and measurement")
    y_unit = Parameter(kind="str", default="1", description="unit of the output")
    k = Parameter("@y_unit/@u_unit", description="proportional gain")
    Ti = Parameter("s", description="integral time", min=0.0, min_inclusive=False)
    y_min = Parameter("@y_unit", -math.inf, "lower output limit")
    y_max = Parameter("@y_unit", math.inf, "upper output limit")
    y_start = Parameter("@y_unit", 0.0, "output before the first sample")
    u_s = RealInput("@u_unit", "set-point")
    u_m = RealInput("@u_unit", "measurement")
    y = RealOutput("@y_unit", "controller output")

    def initial_outputs(self):
        return {"y": self.param["y_start"]}

    def update(self, t, inputs, buffers):
        st = self.state
        st.setdefault("I", 0.0)
        T = float(self.param["period"])
        e = inputs["u_s"] - inputs["u_m"]
        k, Ti = float(self.param["k"]), float(self.param["Ti"])
        I_new = st["I"] + e * T
        y = k * (e + I_new / Ti)
        lo, hi = float(self.param["y_min"]), float(self.param["y_max"])
        if lo <= y <= hi:
            st["I"] = I_new
        else:
            y = min(max(y, lo), hi)
        return {"y": y}


class CycleProfileRecorder(SampledBlock):
    """Records an input over the last engine cycle and outputs it as a crank-angle profile
    (a TableOutput), scaled by a gain: the next cycle replays what the last one measured.

    At each sample (period: one cycle, e.g. 720 deg) the buffer of `u` over the cycle just
    finished is interpolated onto n equally spaced angles from the cycle start; the
    profile value k belongs to the angle offset + k*period/n.

    Parameters:
        n [1] = 1440: number of profile values
        gain [1] = 1
    """

    unit = Parameter(kind="str", default="1", description="unit of the signal")
    n = Parameter(kind="int", default=1440, description="number of profile values")
    gain = Parameter("1", 1.0, "gain applied to the recorded profile")
    u = RealInput("@unit", "recorded input")
    profile = TableOutput("@unit", size="n", description="the recorded profile")

    def update(self, t, inputs, buffers):
        ang = buffers.get("angle")
        n = int(self.param["n"])
        if ang is None or len(ang) < 2:
            return {"profile": np.zeros(n)}
        per = float(self.param["period"])
        a0 = ang[-1] - per
        grid = a0 + np.arange(n) * per / n
        prof = np.interp(grid, ang, buffers["u"])
        return {"profile": float(self.param["gain"]) * prof}
