"""Rotational mechanics (Modelica.Mechanics.Rotational): flanges, inertias, compliant
elements, an ideal gear, sources and sensors. All have a fixed support (the housing)."""

from .components import Damper, Fixed, IdealGear, Inertia, Spring, SpringDamper
from .sensors import AngleSensor, PowerSensor, SpeedSensor, TorqueSensor
from .sources import ConstantSpeed, ConstantTorque, QuadraticSpeedDependentTorque, Speed, Torque

__all__ = ["Fixed", "Inertia", "Spring", "Damper", "SpringDamper", "IdealGear", "Torque",
           "ConstantTorque", "Speed", "ConstantSpeed", "QuadraticSpeedDependentTorque",
           "TorqueSensor", "SpeedSensor", "AngleSensor", "PowerSensor"]
