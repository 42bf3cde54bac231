"""Electrical domain (Modelica.Electrical.Analog): pins, ground, the 48V battery."""

from .basic import Battery, Ground, Resistor

__all__ = ["Battery", "Ground", "Resistor"]
