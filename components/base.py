"""The component API: connectors, parameters, variables, ports and equations.

A component is a class with a docstring, declarations and one method::

    class Inertia(Component):
        '''1D rotational inertia ...'''
        J = Parameter("kg*m^2", description="moment of inertia", min=0, min_inclusive=False)
        phi = Variable("rad", description="absolute rotation angle")
        w = Variable("rad/s", description="absolute angular velocity")
        flange_a = Port(Flange)
        flange_b = Port(Flange)

        def equations(self):
            return [
                eq(self.flange_a.phi, self.phi),
                eq(self.flange_b.phi, self.phi),
                eq(der(self.phi), self.w),
                eq(self.J * der(self.w), self.flange_a.tau + self.flange_b.tau),
            ]

`equations()` is evaluated twice: with pint quantities to check that both sides of every
equation have one dimension (a mismatch names the component, the equation's source line
and both dimensions), and with CasADi symbols named `component.variable` to build the
model. All values are in SI base units, so equations carry no conversion factors.

Connectors group the variables of a port. Their fields are potentials (equal across a
connection), flows (sum to zero across a connection, positive into the component) or
streams (carried with the flow; read with `inStream()`, as Modelica stream connectors).
Signal ports (`RealInput`, `RealOutput`) are a single causal value with a unit.

The API is split by what it declares: `connectors.py`, `declarations.py`,
`equations.py`; this module holds the errors, Component, CrankEvent and SampledBlock, and
is where components import it all from.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from . import units as U
from .connectors import (
    Connector,
    Field,
    Flange,
    Flow,
    FluidPort,
    HeatPort,
    Pin,
    Potential,
    Stream,
    TranslationalFlange,
    class_members,
)
from .declarations import (
    REQUIRED,
    Declaration,
    Held,
    Parameter,
    Port,
    RealInput,
    RealOutput,
    TableInput,
    TableOutput,
    Variable,
    table_size,
)
from .equations import Equation, _ctx, der, eq, inStream, time

# --------------------------------------------------------------------------- errors


class ComponentError(Exception):
    """An error in a component definition or its use; `where` names the component."""

    def __init__(self, message: str, where: str | None = None, hint: str | None = None):
        super().__init__(message)
        self.message = message
        self.where = where
        self.hint = hint

    def __str__(self) -> str:
        s = self.message
        if self.hint:
            s += f" ({self.hint})"
        return s


class EquationDimensionError(ComponentError):
    """The two sides of an equation (or operands inside it) have different dimensions."""


# --------------------------------------------------------------------------- component


class PortView:
    """The values of one port instance during evaluation (attribute access by field)."""

    def __init__(self, path: str, connector: type[Connector], values: dict[str, Any]):
        self._path = path
        self._connector = connector
        self._values = values

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["_values"][name]
        except KeyError:
            raise AttributeError(
                f"port {self.__dict__['_path']} ({self.__dict__['_connector'].kind}) "
                f"has no field '{name}'") from None


REGISTRY: dict[str, type[Component]] = {}
#: names a component may not declare (attributes and methods of the machinery)
RESERVED = {"name", "param", "start", "state", "now", "port_sizes", "declarations",
            "stop_request", "request_stop",
            "abstract", "domain", "equations", "evaluate", "update", "reset",
            "param_decls", "var_decls", "port_decls", "start_values", "time_events",
            "check_parameters", "initial_outputs", "param_unit", "unit_of", "expand_unit",
            "port_size", "is_port_array", "clock_domain", "signal_size", "is_signal_vector"}


class Component:
    """Base of all components. Subclasses declare Parameters, Variables, Ports and
    signals as class attributes and return their equations from `equations()`."""

    abstract: ClassVar[bool] = True
    domain: ClassVar[str] = ""
    declarations: ClassVar[dict[str, Declaration]] = {}

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        decls: dict[str, Declaration] = class_members(cls, Declaration)
        for k in decls:
            if k in RESERVED or k.startswith("_"):
                raise ComponentError(f"{cls.__name__}.{k}: '{k}' is reserved for the "
                                     "component machinery; choose another name")
        cls.declarations = decls
        if not vars(cls).get("abstract", False):
            if cls.__name__ in REGISTRY and REGISTRY[cls.__name__] is not cls:
                old = REGISTRY[cls.__name__]
                if f"{old.__module__}.{old.__qualname__}" != f"{cls.__module__}.{cls.__qualname__}":
                    raise ComponentError(
                        f"component type '{cls.__name__}' is defined twice "
                        f"({old.__module__} and {cls.__module__})")
            REGISTRY[cls.__name__] = cls
        if "domain" not in vars(cls):
            mod = cls.__module__.split(".")
            cls.domain = mod[-2] if len(mod) >= 2 else ""

    # -- declarations by type ---------------------------------------------------------
    @classmethod
    def param_decls(cls) -> dict[str, Parameter]:
        return {k: v for k, v in cls.declarations.items() if isinstance(v, Parameter)}

    @classmethod
    def var_decls(cls) -> dict[str, Variable]:
        return {k: v for k, v in cls.declarations.items() if isinstance(v, Variable)}

    @classmethod
    def port_decls(cls) -> dict[str, Declaration]:
        return {k: v for k, v in cls.declarations.items()
                if isinstance(v, (Port, RealInput, RealOutput))}

    # -- instances -------------------------------------------------------------------
    def __init__(self, name: str, params: dict[str, Any] | None = None,
                 start: dict[str, Any] | None = None):
        """`params` and `start` hold SI magnitudes (floats, arrays) or, for structural
        parameters, Python values. Missing parameters take their defaults."""
        self.name = name
        self.param: dict[str, Any] = {}
        self.start: dict[str, Any] = dict(start or {})
        self._b: dict[str, Any] | None = None
        params = dict(params or {})
        for k, decl in self.param_decls().items():
            if k in params:
                self.param[k] = params.pop(k)
            elif not decl.required:
                d = decl.default
                if decl.kind in ("real", "array") and d is not None and not isinstance(d, str):
                    d = U.to_si(d, self.param_unit(k))
                self.param[k] = d
        if params:
            raise ComponentError(f"unknown parameter(s) {sorted(params)}", where=name)
        self.port_sizes: dict[str, int] = {}

    def _lookup(self, name: str) -> Any:
        if self._b is not None:
            return self._b[name]
        if name in self.param:
            return self.param[name]
        raise AttributeError(f"{type(self).__name__}.{name} has no value outside equations()")

    def param_unit(self, name: str) -> str:
        return self.expand_unit(self.param_decls()[name].unit)

    def unit_of(self, decl: Declaration) -> str:
        return self.expand_unit(getattr(decl, "unit", "1"))

    def expand_unit(self, u: str) -> str:
        """Replace each `@name` in a unit by the value of the string parameter `name`."""
        if "@" not in u:
            return u
        return re.sub(r"@(\w+)", lambda m: f"({self.param.get(m.group(1)) or '1'})", u)

    def port_size(self, name: str) -> int:
        """Number of instances of port `name` (1 for a scalar port)."""
        decl = self.declarations[name]
        size = getattr(decl, "size", None)
        if isinstance(decl, Port) and isinstance(size, str):
            return int(self.param[size])
        if isinstance(decl, Port) and isinstance(size, int):
            return size
        return 1

    def is_port_array(self, name: str) -> bool:
        d = self.declarations[name]
        return isinstance(d, Port) and d.size is not None

    def signal_size(self, name: str) -> int:
        """Number of elements of signal `name` (RealInput/RealOutput): its int size, or
        the value of the parameter that sizes it."""
        size = getattr(self.declarations[name], "size", 1)
        return int(self.param[size]) if isinstance(size, str) else int(size)

    def is_signal_vector(self, name: str) -> bool:
        """A vector signal (addressed name[i]): sized by a parameter, or size > 1."""
        size = getattr(self.declarations[name], "size", 1)
        return isinstance(size, str) or int(size) > 1

    def start_values(self) -> dict[str, Any]:
        """Start values (SI) computed from parameters; override where a start depends on
        parameters (e.g. a volume's mass from p0, T0). YAML `start:` takes precedence."""
        return {}

    def exact_accounts(self) -> list[str]:
        """Integrals (accounts) of this component that stay in the integrator's Newton
        system instead of being CVODES quadratures: their balance with the states is then
        a linear invariant of the BDF formula, exact to round-off at any tolerance (a
        quadrature agrees with the states only to the Newton tolerance). Default none:
        quadratures cost no Jacobian."""
        return []

    def time_events(self) -> list[float]:
        """Times [s] at which the component's equations jump (a step's start time): the
        simulator ends a segment there, so the integrator does not step across a jump."""
        return []

    def crank_events(self) -> list[CrankEvent]:
        """Events at crank angles (the crank domain only): Modelica's `when` + `reinit`.
        Each gives the absolute crank angle of its next occurrence (taken modulo its
        period) and new values for some of the component's states. Their code runs
        between integrator calls, never inside the right-hand side."""
        return []

    def check_parameters(self) -> None:
        """Extra checks of parameter values; raise ComponentError with a hint."""

    def equations(self) -> Iterable[Equation]:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- evaluation -------------------------------------------------------------------
    def evaluate(self, values: dict[str, Any], mode: str, der_fn: Any = None,
                 instream_fn: Any = None, time_value: Any = None) -> list[Equation]:
        """Run equations() with `values` bound (name -> value or PortView)."""
        self._b = values
        prev = (_ctx.mode, _ctx.der, _ctx.instream, getattr(_ctx, "time", None))
        _ctx.mode, _ctx.der, _ctx.instream, _ctx.time = mode, der_fn, instream_fn, time_value
        try:
            return list(self.equations())
        finally:
            self._b = None
            _ctx.mode, _ctx.der, _ctx.instream, _ctx.time = prev

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


@dataclass
class CrankEvent:
    """A discrete event of a component at a crank angle.

    angle(values) -> absolute crank angle [rad] of the event (any real number: it recurs
    every `period`); action(values) -> {state name: new value (SI)}. `values` maps the
    names in `needs` (the component's own variables and inputs) to their values at the
    event. The simulator places events on the output grid of the crank domain (0.5 deg by
    default), so that every integrator segment is a whole number of output intervals.

    check_only: the action only checks the values (it may raise ValueError, never return
    a change): no integrator segment ends at it (a segment end restarts CVODES); the
    simulator runs it after the segment that passed its angle, on the values at that
    output point."""

    name: str
    angle: Any
    action: Any
    needs: tuple[str, ...] = ()
    period: float = 4 * 3.141592653589793
    check_only: bool = False


def doc_summary(cls: type) -> str:
    d = inspect.getdoc(cls) or ""
    return d.strip().splitlines()[0] if d.strip() else ""


# --------------------------------------------------------------------------- sampled blocks


class SampledBlock(Component):
    """A discrete controller or monitor, called at sample instants by the simulator.

    Declare `RealInput`s (read at the sample instant; with `buffer` also as arrays over
    the last sample interval), `RealOutput`s (held constant until the next sample: zero
    order hold) and `TableOutput`s (a profile over crank angle that continuous
    components read). The clock is the parameter `period`: a time ("1 ms"), or a crank
    angle ("0.5 deg", "720 deg": once per engine cycle).

    Override `update(self, t, inputs, buffers) -> dict of outputs`. `inputs` maps input
    names to values (SI) at the sample instant; `buffers` maps names to arrays over the
    interval just finished (with `buffers['t']` and, in the crank domain,
    `buffers['angle']`). Use `self.state` (a dict) for the controller's memory.
    Code here runs between integrator calls, never inside the right-hand side.
    """

    abstract = True
    period = Parameter("@period_unit", description="sample period (time or crank angle)")
    period_unit = Parameter(kind="str", default="s",
                            description="unit of the period: a time or an angle unit")
    offset = Parameter("@period_unit", default=0.0, description="first sample instant")
    resolution = Parameter("@period_unit", default=None,
                           description="spacing of the buffers of inputs (default: the "
                                       "output grid)")

    def equations(self) -> Iterable[Equation]:
        return []

    def reset(self) -> None:
        """Forget the controller's memory (called by the simulator before a run)."""
        self.state: dict[str, Any] = {}
        self.stop_request: str | None = None

    def request_stop(self, reason: str) -> None:
        """Ask the simulator to end the run after this sample (e.g. a steady state)."""
        self.stop_request = reason

    def convergence(self) -> dict[str, Any] | None:
        """How far a block that ends the run at a steady state is from it, for the
        progress display: {"residual": r (the criterion holds at r <= 1), "steady":
        cycles in a row it held, "needed": cycles it must hold, "cycle": n}; None
        (the default) for blocks that do not end the run."""
        return None

    def initial_outputs(self) -> dict[str, Any]:
        """Output values before the first sample (SI); default: zeros."""
        return {}

    def update(self, t: float, inputs: dict[str, Any], buffers: dict[str, np.ndarray]
               ) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def clock_domain(self) -> str:
        """'crank' for a period in an angle unit, 'time' for a period in a time unit."""
        return "crank" if U.is_angle(self.param["period_unit"]) else "time"


def is_symbolic(x: Any) -> bool:
    return isinstance(x, (ca.SX, ca.MX))


__all__ = [
    "Held", "Component", "SampledBlock", "Connector", "Flange", "TranslationalFlange", "FluidPort",
    "HeatPort", "Pin", "Parameter", "Variable", "Port", "RealInput", "RealOutput",
    "TableInput", "TableOutput", "Potential", "Flow", "Stream", "eq", "der", "inStream",
    "time", "REGISTRY", "ComponentError", "EquationDimensionError", "REQUIRED", "field",
    "CrankEvent", "Declaration", "Equation", "Field", "table_size", "is_symbolic",
]
