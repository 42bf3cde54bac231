"""Electrical domain (Modelica.Electrical.Analog)."""
