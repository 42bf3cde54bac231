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

components:
  ecu: {params: {mode: 2, throttle_start: 8 deg, fuel_start: 15 mg}}
  manifold_valve: {params: {opening_start: 0}}
  three_way: {params: {x_start: 1}}

# `cdasys run models/cda.yaml`: the engine without and with each MHSG controller
study:
  type: mhsg
  controller: mhsg_ctrl
  methods: [none, paper, limit_aware]
