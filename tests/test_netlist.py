"""The netlist format: subsystems, parameters and expressions, overlays, overrides."""

from __future__ import annotations

import numpy as np
import pytest

import cdasys
from cdasys.systems.yamlio import NetlistError


def test_subsystem_used_three_times(models):
    m = cdasys.load(models / "examples/shaft_line.yaml")
    comps = m.components
    assert set(comps) >= {"s1.mass", "s1.compliance", "s2.mass", "s3.compliance", "tail"}
    assert comps["s1.mass"].param["J"] == pytest.approx(0.02)
    assert comps["s2.compliance"].param["c"] == pytest.approx(10000.0)   # expression
    assert comps["s3.mass"].param["J"] == pytest.approx(0.03)            # dotted override
    assert comps["s1.compliance"].param["d"] == pytest.approx(0.2)       # default
    r = m.simulate()
    # momentum: the integral of the drive torque equals the total angular momentum
    J = [0.02, 0.02, 0.03, 0.05]
    L = sum(j * r[f"{n}.w"] for j, n in zip(J, ["s1.mass", "s2.mass", "s3.mass", "tail"]))
    impulse = 20.0 * np.clip(r.time - 0.05, 0, None)
    assert np.max(np.abs(L - impulse)) < 1e-6 * impulse.max()


def test_overrides_reach_subsystem_parameters_and_components(models):
    m = cdasys.load(models / "examples/shaft_line.yaml",
                    {"J_seg": "0.04 kg*m^2", "s2.c": "1000 N*m/rad",
                     "s1.compliance.d": "1 N*m*s/rad", "experiment.stop_time": "0.1 s"})
    assert m.components["s1.mass"].param["J"] == pytest.approx(0.04)
    assert m.components["s2.compliance"].param["c"] == pytest.approx(1000.0)
    assert m.components["s1.compliance"].param["d"] == pytest.approx(1.0)
    assert m.experiment.stop_time == pytest.approx(0.1)


def test_unknown_override_suggests(models):
    with pytest.raises(NetlistError) as e:
        cdasys.load(models / "examples/shaft_line.yaml", {"s1.compliance.cc": "1 N*m/rad"})
    assert "s1.compliance (SpringDamper) has no parameter 'cc'" in str(e.value)
    assert "did you mean 'c'" in str(e.value)


def test_overlay_changes_a_base_in_one_place(netlist):
    netlist("base.yaml", """
components:
  src: {type: ConstantTorque, params: {tau_constant: 2 N*m}}
  J1: {type: Inertia, params: {J: 1 kg*m^2}}
  spring: {type: Spring, params: {c: 100 N*m/rad}}
  J2: {type: Inertia, params: {J: 1 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
  - [J1.flange_b, spring.flange_a]
  - [spring.flange_b, J2.flange_a]
experiment: {stop_time: 1 s}
""")
    f = netlist("variant.yaml", """
extends: base.yaml
components:
  J1: {params: {J: 3 kg*m^2}}
  damper: {type: Damper, params: {d: 5 N*m*s/rad}}
disconnect:
  - [spring.flange_b, J2.flange_a]
remove: [J2]
connections:
  - [spring.flange_b, damper.flange_a]
  - [damper.flange_b, ground.flange]
  - [J1.flange_b, tach.flange]
experiment: {stop_time: 20 s}
""")
    text = f.read_text().replace("remove: [J2]", "remove: [J2]\n")
    f.write_text(text.replace("components:\n  J1:", "components:\n  ground: {type: Fixed}\n"
                              "  tach: {type: SpeedSensor}\n  J1:"))
    m = cdasys.load(f)
    assert "J2" not in m.components and m.components["J1"].param["J"] == 3.0
    assert m.experiment.stop_time == 20.0
    r = m.simulate()
    # spring and damper in series to ground: J1 creeps at tau/d with the spring
    # carrying the drive torque
    assert r["J1.w"][-1] == pytest.approx(2.0 / 5.0, rel=1e-3)
    assert r["spring.tau"][-1] == pytest.approx(-2.0, rel=1e-3)  # tau = c (phi_b - phi_a)


def test_errors_point_into_the_file_that_holds_the_entry(netlist):
    netlist("base.yaml", """
components:
  J1: {type: Inertia, params: {J: 1 kg*m^2}}
  src: {type: ConstantTorque, params: {tau_constant: 2 N*m}}
connections:
  - [src.flange, J1.flange_a]
""")
    f = netlist("over.yaml", """extends: base.yaml
components:
  J1: {params: {J: 1 m}}
""")
    with pytest.raises(NetlistError) as e:
        cdasys.load(f)
    assert "over.yaml:3" in str(e.value)


def test_port_arrays_sized_from_connections(netlist):
    f = netlist("plenum.yaml", """
components:
  a: {type: Ambient, params: {p: 2 bar, medium: air_const}}
  o1: {type: Orifice, params: {A: 1 mm^2, medium: air_const}}
  o2: {type: Orifice, params: {A: 1 mm^2, medium: air_const}}
  o3: {type: Orifice, params: {A: 2 mm^2, medium: air_const}}
  v: {type: Volume, params: {V: 1 l, medium: air_const}}
  out: {type: Ambient, params: {p: 1 bar, medium: air_const}}
connections:
  - [a.ports.1, o1.port_a]
  - [a.ports.2, o2.port_a]
  - [o1.port_b, v.ports.1]
  - [o2.port_b, v.ports.2]
  - [v.ports.3, o3.port_a]
  - [o3.port_b, out.ports.1]
experiment: {stop_time: 60 s}
""")
    m = cdasys.load(f)
    assert m.components["v"].port_size("ports") == 3
    assert m.components["a"].port_size("ports") == 2
    r = m.simulate()
    # steady state: inflow through two small orifices equals outflow through the large
    assert r["o1.m_flow"][-1] + r["o2.m_flow"][-1] == pytest.approx(r["o3.m_flow"][-1],
                                                                   rel=1e-4)


def test_parameter_expression_with_units(netlist):
    f = netlist("expr.yaml", """
parameters:
  r: 0.1 m
  m: 2 kg
components:
  J1: {type: Inertia, params: {J: 0.5 * $m * $r ** 2}}
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
connections:
  - [src.flange, J1.flange_a]
""")
    m = cdasys.load(f)
    assert m.components["J1"].param["J"] == pytest.approx(0.01)
