"""Engine domain: cylinder with the SI turbulent flame model, poppet valves with VVT,
throttle, commanded valves, a cylinder that replays a pressure trace (HIL), Chen-Flynn
friction (its coefficients from Sandoval and Heywood's friction model:
friction_model.py), cycle monitor and engine control, and the combustion analysis of
pressure traces."""

from .airpath import ElectricSupercharger, HeatExchanger, ThreeWayValve
from .control import CycleMonitor, EngineControl
from .crank import ChenFlynnFriction
from .cylinder import Cylinder
from .trace import PressureTraceCylinder
from .valves import CommandedValve, PoppetValve, Throttle

__all__ = ["Cylinder", "PoppetValve", "Throttle", "CommandedValve", "ChenFlynnFriction",
           "CycleMonitor", "EngineControl", "ThreeWayValve", "HeatExchanger",
           "ElectricSupercharger", "PressureTraceCylinder"]
