"""Thermal domain (Modelica.Thermal.HeatTransfer)."""
