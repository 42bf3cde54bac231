description: >
  The paper's engine in cylinder-deactivation (two-cylinder) mode at 1000 rpm and 2 bar
  BMEP: the base netlist with the intake manifold valve closed, the three-way exhaust
  valve routing the exhaust of cylinders 1 and 4 back to intake manifold 2, and no fuel
  and no spark in cylinders 1 and 4. Cylinders 2 and 3 carry the load.

extends: lib/engine_base.yaml

parameters:
  speed: 1000 rpm
  bmep: 2 bar
  p_int: 0.5 bar
  # The closed loop of the deactivated cylinders (manifold 2, cylinders 1 and 4, their
  # exhaust runners, the three-way valve) holds its gas between two leaks: the closed
  # manifold valve (to manifold 1) and the closed branch of the three-way valve (to the
  # exhaust). With equal leak areas the flows balance at about 0.74 bar (isentropic
  # orifice flow, exhaust 1.01 bar / 800 K, manifold 1 0.55 bar, loop 410 K; docs/mhsg.md);
  # the loop starts there. Its charge sets the gas-spring torque of cylinders 1 and 4.
  p_loop: 0.74 bar
  T_loop: 410 K
  leak: 2 mm^2

components:
  ecu: {params: {mode: 2, throttle_start: 8 deg, fuel_start: 15 mg}}
  manifold_valve: {params: {opening_start: 0, A_leak: $leak}}
  three_way: {params: {x_start: 1, A_leak: $leak}}
  manifold2: {params: {p_start: $p_loop, T_start: $T_loop}}
  collector14: {params: {p_start: $p_loop, T_start: $T_loop}}
  # cylinders 1 and 4 never fire in this run: built without combustion (no flame maths)
  cyl1: {params: {p_start: $p_loop, T_start: $T_loop, combustion: false}}
  cyl4: {params: {p_start: $p_loop, T_start: $T_loop, combustion: false}}

# `cdasys run models/cda.yaml`: the engine without and with each MHSG controller
study:
  type: mhsg
  controller: mhsg_ctrl
  methods: [none, paper, limit_aware]
