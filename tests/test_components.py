"""Every registered component type: equations dimensionally consistent and locally
balanced (one test covers all, so a new component cannot skip it)."""

from __future__ import annotations

import numpy as np
import pytest

from cdasys.components import load_all
from cdasys.components.base import (
    Component,
    EquationDimensionError,
    Flange,
    Parameter,
    Port,
    Variable,
    der,
    eq,
)
from cdasys.solver.flatten import check_units, instantiate


def sample_component(cls: type[Component]) -> Component:
    """An instance with plausible values for the required parameters."""
    params = {}
    for k, d in cls.param_decls().items():
        if not d.required:
            continue
        if d.kind == "array":
            params[k] = np.array([1.0, 2.0, 3.0])
        elif d.kind == "int":
            params[k] = 2
        elif d.kind == "str":
            params[k] = d.choices[0] if d.choices else "1"
        elif d.kind == "bool":
            params[k] = False
        else:
            lo = d.min if d.min is not None else 0.0
            params[k] = lo + 1.0
    if "x1" in cls.param_decls():  # a 2-D table: 3 x 3 values
        params["values"] = np.arange(9.0)
    return cls(f"sample_{cls.__name__}", params)


TYPES = sorted(load_all().items())


@pytest.mark.parametrize("name, cls", TYPES, ids=[n for n, _ in TYPES])
def test_dimensions_and_local_balance(name, cls):
    comp = sample_component(cls)
    check_units(comp)
    flat = instantiate({comp.name: comp}, check=False)
    n_eq, owed, names = flat.local_balance[comp.name]
    assert n_eq == owed, f"{name}: {n_eq} equations for {owed} unknowns {names}"


def test_registry_has_the_modelica_names():
    reg = load_all()
    for n in ["Fixed", "Inertia", "Spring", "Damper", "SpringDamper", "IdealGear", "Torque",
              "Speed", "TorqueSensor", "SpeedSensor", "Ambient", "Volume", "Orifice",
              "Constant", "Step", "LookupTable"]:
        assert n in reg


def test_dimension_error_names_component_and_equation():
    class BadSpring(Component):
        c = Parameter("N*m/rad", 1.0, "stiffness")
        tau = Variable("N*m")
        phi = Variable("rad")
        flange = Port(Flange)

        def equations(self):
            return [eq(self.flange.phi, self.phi),
                    eq(self.tau, self.c * der(self.phi)),   # N*m/s on the right
                    eq(self.flange.tau, self.tau)]

    comp = BadSpring("spring1")
    with pytest.raises(EquationDimensionError) as e:
        check_units(comp)
    msg = str(e.value)
    assert "spring1 (BadSpring)" in msg and "tau = c * der(phi)" in msg
    assert "[mass] * [length] ** 2 / [time] ** 2" in msg and "/ [time] ** 3" in msg


def test_dimension_error_inside_an_expression():
    class BadSum(Component):
        a = Parameter("m", 1.0)
        b = Parameter("s", 1.0)
        x = Variable("m")

        def equations(self):
            return [eq(self.x, self.a + self.b)]

    with pytest.raises(EquationDimensionError) as e:
        check_units(BadSum("bad"))
    assert "bad (BadSum)" in str(e.value) and "self.a + self.b" in str(e.value)
