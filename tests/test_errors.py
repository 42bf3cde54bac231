"""Bad input: a one-line error with file and line, a non-zero exit, no traceback."""

from __future__ import annotations

import re

import pytest

GOOD = """components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
experiment: {stop_time: 0.1 s}
"""


def check_error(proc, file_line: str | None, *words: str) -> str:
    err = proc.stderr.strip()
    assert proc.returncode != 0, proc.stdout
    assert "Traceback" not in err, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("error: ")
    if file_line:
        assert file_line in err, err
    for w in words:
        assert w in err, err
    return err


def test_good_netlist_runs(cli, netlist, tmp_path):
    f = netlist("good.yaml", GOOD)
    p = cli("run", str(f), "--out", str(tmp_path / "run"))
    assert p.returncode == 0, p.stderr


def test_yaml_syntax_error(cli, netlist):
    f = netlist("bad.yaml", GOOD.replace("J1: {type: Inertia,", "J1: {type: Inertia"))
    check_error(cli("check", str(f)), "bad.yaml:3", "YAML syntax error")


def test_unknown_component_type(cli, netlist):
    f = netlist("bad.yaml", GOOD.replace("type: Inertia", "type: Inertai"))
    check_error(cli("check", str(f)), "bad.yaml:3", "unknown component type 'Inertai'",
                "did you mean 'Inertia'")


def test_a_sweep_given_to_run_says_to_sweep_it(cli, netlist):
    """`cdasys run` on a sweep file (model: and grid:) names the command that runs it."""
    f = netlist("map.yaml", "model: base.yaml\ngrid:\n  speed: \"[1000, 2000] rpm\"\n")
    check_error(cli("run", str(f)), "map.yaml:1", "unknown section 'model'", "cdasys sweep")


def test_unknown_port(cli, netlist):
    f = netlist("bad.yaml", GOOD.replace("J1.flange_a]", "J1.flange_c]"))
    check_error(cli("check", str(f)), "bad.yaml:5", "has no port 'flange_c'", "flange_a")


def test_ports_of_different_kinds(cli, netlist):
    f = netlist("bad.yaml", GOOD.replace("connections:", """  tank: {type: Volume, params: {V: 1 l}}
connections:
  - [tank.ports.1, J1.flange_b]"""))
    check_error(cli("check", str(f)), "bad.yaml:6", "different kinds",
                "tank.ports[1] (fluid port)", "J1.flange_b (rotational flange)")


def test_parameter_with_wrong_dimension(cli, netlist):
    f = netlist("bad.yaml", GOOD.replace("J: 0.15 kg*m^2", "J: 3 m"))
    check_error(cli("check", str(f)), "bad.yaml:3", "J1 (Inertia), parameter J",
                "kg*m^2", "'3 m'", "[length]")


def test_missing_parameter(cli, netlist):
    f = netlist("bad.yaml", GOOD.replace("params: {J: 0.15 kg*m^2}", "params: {}"))
    check_error(cli("check", str(f)), "bad.yaml:3", "needs parameter 'J'", "kg*m^2")


def test_value_not_a_number(cli, netlist):
    f = netlist("bad.yaml", GOOD.replace("J: 0.15 kg*m^2", "J: heavy"))
    check_error(cli("check", str(f)), "bad.yaml:3", "'heavy' is not a number")


def test_number_without_unit(cli, netlist):
    f = netlist("bad.yaml", GOOD.replace("J: 0.15 kg*m^2", "J: 0.15"))
    check_error(cli("check", str(f)), "bad.yaml:3", "must be in kg*m^2", "0.15 kg*m^2")


USER_LIB = '''
from cdasys.components.base import Component, Flange, Parameter, Port, Variable, der, eq

class LeakyInertia(Component):
    """An inertia that forgot its torque balance."""
    J = Parameter("kg*m^2", 1.0)
    phi = Variable("rad")
    w = Variable("rad/s")
    flange = Port(Flange)

    def equations(self):
        return [eq(self.flange.phi, self.phi), eq(der(self.phi), self.w)]

class DoubleInertia(Component):
    """An inertia with one equation too many."""
    J = Parameter("kg*m^2", 1.0)
    phi = Variable("rad")
    w = Variable("rad/s")
    flange = Port(Flange)

    def equations(self):
        return [eq(self.flange.phi, self.phi), eq(der(self.phi), self.w),
                eq(self.J * der(self.w), self.flange.tau), eq(self.w, 0 * self.w)]
'''


@pytest.mark.parametrize("tname, words", [
    ("LeakyInertia", ["leaky (LeakyInertia) has 2 equations for 3 unknowns", "missing"]),
    ("DoubleInertia", ["leaky (DoubleInertia) has 4 equations for 3 unknowns", "too many"]),
])
def test_unbalanced_component_is_named(cli, netlist, tname, words):
    netlist("mylib.py", USER_LIB)
    f = netlist("bad.yaml", f"""library: [mylib.py]
components:
  src: {{type: ConstantTorque, params: {{tau_constant: 1 N*m}}}}
  leaky: {{type: {tname}}}
connections:
  - [src.flange, leaky.flange]
""")
    check_error(cli("check", str(f)), "bad.yaml:4", *words)


def test_overdetermined_system_is_named(cli, netlist):
    f = netlist("bad.yaml", """components:
  a: {type: ConstantSpeed, params: {w_fixed: 10 rad/s}}
  b: {type: ConstantSpeed, params: {w_fixed: 20 rad/s}}
connections:
  - [a.flange, b.flange]
""")
    err = check_error(cli("check", str(f)), "bad.yaml:", "cannot be solved")
    assert re.search(r"\b[ab]\b", err)


def test_netlist_that_connects_nothing(cli, netlist):
    f = netlist("bad.yaml", GOOD.split("connections:")[0])
    check_error(cli("check", str(f)), "bad.yaml", "connects nothing")


def test_file_that_does_not_exist(cli, tmp_path):
    check_error(cli("run", str(tmp_path / "nope.yaml")), None, "no such file",
                "nope.yaml")


def test_unconnected_required_port(cli, netlist):
    f = netlist("bad.yaml", GOOD.replace("  - [src.flange, J1.flange_a]\n",
                                         "  - [src.flange, J1.flange_a]\n") +
                "")
    f.write_text(f.read_text().replace("connections:", """  o: {type: Orifice, params: {A: 1 mm^2}}
connections:"""))
    check_error(cli("check", str(f)), "bad.yaml:4", "port o.port_a (fluid port) is not "
                "connected")


def test_bad_override(cli, models):
    p = cli("check", str(models / "examples/two_inertias.yaml"), "--set", "J1.K=3 kg*m^2")
    check_error(p, "--set", "J1 (Inertia) has no parameter 'K'", "its parameters: J")
    p = cli("check", str(models / "examples/two_inertias.yaml"), "--set", "J3.J=3 kg*m^2")
    check_error(p, "--set", "no such parameter", "did you mean 'J2.J'")
