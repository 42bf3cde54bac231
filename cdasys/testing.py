"""A harness for component-level unit tests (users write these too).

Put one component between sources and sinks of its port kinds, simulate, read its
variables — in a few lines of pytest::

    from cdasys.testing import Bench

    def test_orifice_chokes():
        b = Bench("Orifice", A="1 cm^2", Cd=1, medium="air_const")
        b.attach("port_a", "Ambient", p="3 bar", T="300 K", medium="air_const")
        b.attach("port_b", "Ambient", p="1 bar", T="300 K", medium="air_const")
        r = b.simulate("1 ms")
        assert r["dut.m_flow"][-1] > 0

The component under test is named `dut`. Values carry units as in netlists. Ports left
without a partner get a default partner of their kind when one exists (a flange: free;
a real input: a Constant you give with `inputs`). Anything can be connected by name
with `connect("dut.flange_b", "load.flange_a")`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from cdasys.solver import Result, Simulator, compile_model
from cdasys.solver.flatten import Connection
from cdasys.solver.pipeline import Compiled
from cdasys.systems.build import make_component
from cdasys.systems.netlist import ComponentSpec
from cdasys.systems.yamlio import NetlistError

__all__ = ["Bench", "make"]


def make(type_name: str, name: str = "dut", start: dict[str, Any] | None = None,
         **params: Any) -> Any:
    """One component from a type name and parameter values with units."""
    spec = ComponentSpec(name, type_name, {k: (v, f"<{name}.{k}>") for k, v in params.items()},
                         {k: (v, f"<{name}.{k}>") for k, v in (start or {}).items()},
                         f"<{name}>")
    return make_component(spec, {})


class Bench:
    """A small test bench around one component."""

    def __init__(self, type_name: str, start: dict[str, Any] | None = None,
                 library: str | Path | list[str | Path] | None = None, **params: Any):
        """`library`: a Python file of your own components (or a list of them), loaded
        as a netlist's `library:` is, before the component is made."""
        from cdasys.systems.build import load_library
        libs = [library] if isinstance(library, (str, Path)) else list(library or [])
        for lib in libs:
            load_library(Path(lib), f"Bench(library={lib})")
        self.components: dict[str, Any] = {"dut": make(type_name, "dut", start, **params)}
        self.connections: list[Connection] = []
        self._n = 0

    def add(self, name: str, type_name: str, start: dict[str, Any] | None = None,
            **params: Any) -> Bench:
        if name in self.components:
            raise NetlistError(f"the bench already has a component '{name}'")
        self.components[name] = make(type_name, name, start, **params)
        return self

    def connect(self, *ports: str) -> Bench:
        self.connections.append(Connection(list(ports), "bench"))
        return self

    def attach(self, port: str, type_name: str, partner_port: str | None = None,
               start: dict[str, Any] | None = None, **params: Any) -> str:
        """Connect a new component of `type_name` to `dut.<port>`; returns its name.
        The partner's port is `partner_port`, else its first port of a matching kind
        (port arrays: element 1)."""
        self._n += 1
        name = f"{type_name.lower()}{self._n}"
        comp = make(type_name, name, start, **params)
        self.components[name] = comp
        if partner_port is None:
            partner_port = next(iter(comp.port_decls()))
            if comp.is_port_array(partner_port):
                partner_port += "[1]"
        self.connect(f"dut.{port}", f"{name}.{partner_port}")
        return name

    def compile(self) -> Compiled:
        return compile_model(self.components, self.connections)

    def simulate(self, stop_time: str | float = "1 s", **settings: Any) -> Result:
        from cdasys.systems.model import parse_experiment
        exp = parse_experiment(None, {"stop_time": (stop_time, "bench"),
                                      **{k: (v, "bench") for k, v in settings.items()}})
        exp.progress = False
        return Simulator(self.compile(), exp).run()



def isentropic_mass_flow(CdA: float, p0: float, T0: float, pT: float, gamma: float,
                         R: float) -> float:
    """Heywood (1988) Eqs. C.8 and C.9: the mass flow (kg/s) of an ideal gas through a
    restriction of effective area CdA (m^2) from stagnation state (p0 [Pa], T0 [K]) to
    the throat pressure pT [Pa], choked below the critical pressure ratio. An
    independent reference for tests of orifices and valves."""
    pr = pT / p0
    crit = (2 / (gamma + 1)) ** (gamma / (gamma - 1))
    if pr <= crit:
        return CdA * p0 / math.sqrt(R * T0) * math.sqrt(gamma) * (
            2 / (gamma + 1)) ** ((gamma + 1) / (2 * (gamma - 1)))
    return CdA * p0 / math.sqrt(R * T0) * pr ** (1 / gamma) * math.sqrt(
        2 * gamma / (gamma - 1) * (1 - pr ** ((gamma - 1) / gamma)))
