"""Signals (Modelica.Blocks): sources, lookup tables, math blocks and sampled blocks.

Signals carry a unit: a block's `unit` parameter (taken from its values when not given,
e.g. `height: 10 N*m` sets the unit of a Step to N*m)."""

from .discrete import CycleProfileRecorder, DiscretePI, SampleHold
from .math import Add, Feedback, Gain
from .sources import Constant, ProfileSource, Ramp, Sine, Step, TimeTable
from .tables import LookupTable, LookupTable2D

__all__ = ["Constant", "Step", "Ramp", "Sine", "TimeTable", "ProfileSource", "LookupTable",
           "LookupTable2D", "Gain", "Add", "Feedback", "DiscretePI", "SampleHold",
           "CycleProfileRecorder"]
