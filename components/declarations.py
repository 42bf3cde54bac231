"""Declarations of a component (the component API, `base.py`): parameters, variables,
held values, ports, signal inputs and outputs, and the table inputs and outputs of
profiles written by sampled blocks."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from .connectors import Connector

# --------------------------------------------------------------------------- declarations

REQUIRED = object()


class Declaration:
    name: str = ""
    owner: type | None = None
    description: str = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name
        self.owner = owner

    def __get__(self, inst: Any, owner: type | None = None) -> Any:
        if inst is None:
            return self
        return inst._lookup(self.name)

    def __set__(self, inst: Any, value: Any) -> None:
        raise AttributeError(f"{type(inst).__name__}.{self.name} is a declaration; set "
                             "parameter values through the netlist or the constructor")


class Parameter(Declaration):
    """A parameter with a unit, a default (or REQUIRED), a description and a range.

    kind: "real" (a number, tunable after compilation), "array" (numbers; tunable),
    "int", "bool", "str" (structural: fixed when the model is built).
    unit may be "@other" to take the unit from the string parameter `other`.
    """

    def __init__(self, unit: str = "1", default: Any = REQUIRED, description: str = "",
                 min: float | None = None, max: float | None = None, *,
                 min_inclusive: bool = True, kind: str = "real",
                 choices: Iterable[Any] | None = None, structural: bool | None = None,
                 size: int | None = None):
        self.unit = unit
        self.default = default
        self.description = description
        self.min = min
        self.max = max
        self.min_inclusive = min_inclusive
        self.kind = kind
        self.choices = tuple(choices) if choices is not None else None
        self.structural = (kind in ("int", "bool", "str")) if structural is None else structural
        self.size = size

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


class Variable(Declaration):
    """A continuous variable: unit, start value (in `unit`), nominal magnitude, size."""

    def __init__(self, unit: str = "1", start: float | Iterable[float] = 0.0,
                 description: str = "", nominal: float | None = None, size: int = 1,
                 min: float | None = None, max: float | None = None):
        self.unit = unit
        self.start = start
        self.description = description
        self.nominal = nominal
        self.size = size
        self.min = min
        self.max = max


class Held(Declaration):
    """A value held constant between a component's events (Modelica's discrete Real):
    a known of the continuous system, written only by the component's crank events
    (e.g. the state at the spark that the flame model refers to)."""

    def __init__(self, unit: str = "1", start: float = 0.0, description: str = "",
                 nominal: float | None = None):
        self.unit = unit
        self.start = start
        self.description = description
        self.nominal = nominal


class Port(Declaration):
    """An acausal port of a connector type. `size` > 1 or a parameter name makes an
    array of ports, addressed `name[1]` .. `name[n]` in netlists (1-based, as Modelica)."""

    def __init__(self, connector: type[Connector], description: str = "",
                 optional: bool | None = None, size: int | str | None = None):
        self.connector = connector
        self.description = description
        self.optional = connector.optional if optional is None else optional
        self.size = size

    @property
    def kind(self) -> str:
        return self.connector.kind


class RealInput(Declaration):
    """A causal input signal with a unit (may be "@param" for a unit parameter). `size` > 1
    or the name of an int parameter makes a vector signal, addressed `name[1]` ..
    `name[n]` (`name.1` ..) in netlists; one sized by a parameter is a vector even of one
    element."""

    kind = "real input"

    def __init__(self, unit: str = "1", description: str = "", optional: bool = False,
                 size: int | str = 1, default: float | None = None):
        self.unit = unit
        self.description = description
        self.optional = optional or default is not None
        self.size = size
        self.default = default


class RealOutput(Declaration):
    """A causal output signal with a unit; `size` as for RealInput."""

    kind = "real output"

    def __init__(self, unit: str = "1", description: str = "", size: int | str = 1):
        self.unit = unit
        self.description = description
        self.size = size
        self.optional = True


class TableOutput(Declaration):
    """A sampled block's output that is a profile: `size` values over a grid of crank
    angle (or time), held as a whole until the next sample."""

    kind = "table output"

    def __init__(self, unit: str = "1", size: int | str = 1440, description: str = ""):
        self.unit = unit
        self.size = size
        self.description = description
        self.optional = True


class TableInput(Declaration):
    """A continuous component's input that is a whole profile (a vector of values)."""

    kind = "table input"

    def __init__(self, unit: str = "1", size: int | str = 1440, description: str = ""):
        self.unit = unit
        self.size = size
        self.description = description
        self.optional = False


def table_size(comp: Any, decl: Declaration) -> int:
    """The number of values of a table declaration of `comp` (a size or a parameter's name)."""
    s = getattr(decl, "size", 1)
    return int(comp.param[s]) if isinstance(s, str) else int(s)
