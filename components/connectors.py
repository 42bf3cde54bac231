"""Connectors (the component API, `base.py`): the fields of a port, potentials (equal
across a connection), flows (summing to zero, positive into the component) and streams
(carried with the flow, read with inStream()), and the connectors of the library's
domains (Flange, TranslationalFlange, FluidPort, HeatPort, Pin)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

# --------------------------------------------------------------------------- connectors


def class_members(cls: type, kind: type) -> dict[str, Any]:
    """The class attributes of type `kind` of cls and its bases, by name, a subclass's
    overriding its base's, in declaration order from the root of the hierarchy (a
    connector's fields, a component's declarations)."""
    out: dict[str, Any] = {}
    for base in reversed(cls.__mro__):
        for k, v in vars(base).items():
            if isinstance(v, kind):
                out[k] = v
    return out


@dataclass(frozen=True)
class Field:
    """One variable of a connector: its role, unit and size."""

    role: str  # "potential" | "flow" | "stream"
    unit: str
    size: int = 1
    description: str = ""


def Potential(unit: str, description: str = "", size: int = 1) -> Field:  # noqa: N802
    return Field("potential", unit, size, description)


def Flow(unit: str, description: str = "", size: int = 1) -> Field:  # noqa: N802
    return Field("flow", unit, size, description)


def Stream(unit: str, description: str = "", size: int = 1) -> Field:  # noqa: N802
    return Field("stream", unit, size, description)


class Connector:
    """Base of acausal connectors. Subclasses list their fields as class attributes."""

    kind: ClassVar[str] = "connector"
    #: may the port stay unconnected? (then every flow of it is zero)
    optional: ClassVar[bool] = False
    fields: ClassVar[dict[str, Field]] = {}

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        cls.fields = class_members(cls, Field)


class Flange(Connector):
    """Rotational flange (Modelica.Mechanics.Rotational.Interfaces.Flange)."""

    kind = "rotational flange"
    optional = True
    phi = Potential("rad", "absolute rotation angle")
    tau = Flow("N*m", "cut torque, positive into the component")


class TranslationalFlange(Connector):
    """Translational flange (Modelica.Mechanics.Translational.Interfaces.Flange)."""

    kind = "translational flange"
    optional = True
    s = Potential("m", "absolute position")
    f = Flow("N", "cut force, positive into the component")


class FluidPort(Connector):
    """Fluid port (Modelica.Fluid.Interfaces.FluidPort) for the engine gas.

    Composition is carried as the mass fractions Xi = (fuel vapour, burned gas); fresh
    air is 1 - sum(Xi). The temperature rides beside the enthalpy: exact through the
    two-port connections of a netlist; where three or more ports meet it is mixed like h,
    by outflow weights (a flow-weighted mean, not the temperature of the mixed h)."""

    kind = "fluid port"
    optional = False
    p = Potential("Pa", "pressure")
    m_flow = Flow("kg/s", "mass flow rate, positive into the component")
    h_outflow = Stream("J/kg", "specific enthalpy of the fluid leaving through the port")
    Xi_outflow = Stream("1", "mass fractions (fuel, burned gas) leaving through the port",
                        size=2)
    T_outflow = Stream("K", "temperature of the fluid leaving through the port (carried "
                       "beside h so that flow components need no inversion of h(T))")


class HeatPort(Connector):
    """Thermal port (Modelica.Thermal.HeatTransfer.Interfaces.HeatPort)."""

    kind = "heat port"
    optional = True
    T = Potential("K", "port temperature")
    Q_flow = Flow("W", "heat flow rate, positive into the component")


class Pin(Connector):
    """Electrical pin (Modelica.Electrical.Analog.Interfaces.Pin)."""

    kind = "electrical pin"
    optional = False
    v = Potential("V", "potential")
    i = Flow("A", "current, positive into the component")
