"""The flat system: every scalar variable and equation of a model, named in the user's terms.

This is what the compile steps pass to each other. Every variable is named
`component.variable` (`cyl1.valve_in.port_a.m_flow`, `der(crank.w)`,
`inStream(plenum.ports[2].h_outflow)`); every equation says where it came from (the
component and the source line of its equation, or the connection set). Each step of the
pipeline can be inspected: `FlatSystem.summary()` and `describe_equation()`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca

from .errors import CompileError

if TYPE_CHECKING:
    from cdasys.components.base import Connector

#: kinds of variables that are unknowns of the continuous system
UNKNOWN_KINDS = {"var", "potential", "flow", "stream", "instream", "input", "output", "der",
                 "table_in"}
#: kinds of knowns: parameters and the held outputs of sampled blocks
KNOWN_KINDS = {"param", "discrete", "table", "held"}


@dataclass
class Var:
    name: str
    sym: ca.SX
    unit: str
    kind: str
    component: str
    start: float = 0.0
    nominal: float = 1.0
    description: str = ""
    #: for a derivative variable: the name of the variable it is the derivative of
    base: str | None = None
    #: for a port field: the port path ("comp.port"); for inStream: the stream variable
    port: str | None = None
    field: str | None = None
    value: Any = None  # for parameters: the SI value
    min: float | None = None
    max: float | None = None
    #: the start value was given (netlist start: or a component's start_values)
    start_given: bool = False
    #: an account kept in the Newton system (Component.exact_accounts), not a quadrature
    exact: bool = False


@dataclass
class Eq:
    res: ca.SX
    origin: str
    component: str | None = None
    kind: str = "component"  # component | connection | default | derivative
    #: for a differentiated equation: index of the equation it is the derivative of
    parent: int | None = None


@dataclass
class ConnectionSet:
    ports: list[str]
    kind: str
    where: str = ""


@dataclass
class FlatSystem:
    vars: dict[str, Var] = field(default_factory=dict)
    eqs: list[Eq] = field(default_factory=list)
    time: ca.SX = field(default_factory=lambda: ca.SX.sym("time"))
    #: state variable name -> its derivative variable name
    der_of: dict[str, str] = field(default_factory=dict)
    #: alias variable name -> (sign, root name)
    aliases: dict[str, tuple[float, str]] = field(default_factory=dict)
    #: connection sets as built by connect()
    sets: list[ConnectionSet] = field(default_factory=list)
    #: table input variable names per (block, output) -> list of var names
    tables: dict[str, list[str]] = field(default_factory=dict)
    components: dict[str, Any] = field(default_factory=dict)
    #: discrete outputs of sampled blocks: "block.output" -> var names
    discrete: dict[str, list[str]] = field(default_factory=dict)
    #: the names of the steps that produced this system, in order
    steps: list[str] = field(default_factory=list)

    def add_var(self, v: Var) -> Var:
        if v.name in self.vars:
            raise ValueError(f"duplicate variable {v.name}")
        self.vars[v.name] = v
        return v

    def by_sym(self) -> dict[str, Var]:
        return {v.sym.name(): v for v in self.vars.values()}

    def unknowns(self) -> list[Var]:
        return [v for v in self.vars.values()
                if v.kind in UNKNOWN_KINDS and v.name not in self.aliases]

    def knowns(self, kind: str | None = None) -> list[Var]:
        return [v for v in self.vars.values() if v.kind in KNOWN_KINDS
                and (kind is None or v.kind == kind)]

    def states(self) -> list[str]:
        return [n for n in self.der_of]

    def summary(self) -> dict[str, int]:
        unk = self.unknowns()
        return {
            "components": len(self.components),
            "variables": len(unk) + len(self.aliases),
            "equations": len(self.eqs),
            "aliases_eliminated": len(self.aliases),
            "states": len(self.der_of),
            "parameters": len(self.knowns("param")),
        }

    def describe_equation(self, i: int) -> str:
        return self.eqs[i].origin


def sym_names(expr: ca.SX) -> list[str]:
    """Names of the symbols an expression depends on."""
    return [s.name() for s in ca.symvar(expr)]


@dataclass
class Connection:
    ports: list[str]
    where: str = ""  # "file.yaml:12"


@dataclass
class PortInfo:
    path: str
    component: str
    decl_name: str
    kind: str          # connector kind or "real input" ...
    role: str          # "acausal" | "input" | "output" | "table_out" | "table_in"
    connector: type[Connector] | None
    fields: dict[str, list[str]]  # field -> variable names
    optional: bool
    unit: str | None = None
    default: float | None = None


def split_port(ref: str) -> tuple[str, str]:
    """'cyl1.valve.port_a' -> ('cyl1.valve', 'port_a'); 'v.ports[2]' -> ('v', 'ports[2]')."""
    if "." not in ref:
        raise CompileError(f"'{ref}' is not of the form component.port")
    comp, port = ref.rsplit(".", 1)
    return comp, port
