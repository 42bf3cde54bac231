description: >
  An inline-3 of the paper's cylinders (3 x 0.395 L = 1.18 L) in CDA mode at 1000 rpm and
  2 bar BMEP: firing order 1-2-3 (a TDC every 240 deg), cylinder 1 deactivated (on intake
  manifold 2, the collector and the three-way valve: the closed loop), cylinders 2 and 3
  firing 240 / 480 deg apart. The base netlist's parts and wiring; only the engine data
  and the first guesses of the ECU differ. `cdasys run models/variants/i3.yaml` runs the
  MHSG study (no MHSG, the general target, the limit-aware controller).

extends: ../lib/engine_base.yaml

engine:
  cylinders: 3
  firing_order: [1, 2, 3]
  deactivated: [1]
  mode: cda

parameters:
  speed: 1000 rpm
  bmep: 2 bar

components:
  # two firing cylinders carry the engine's load: 1.5 x the four-cylinder's per cylinder
  ecu: {params: {fuel_start: 11 mg, throttle_start: 6 deg}}

study:
  type: mhsg
  controller: mhsg_ctrl
  methods: [none, general, limit_aware]
