description: >
  An inline-6 of the paper's cylinders (6 x 0.395 L = 2.37 L) in CDA mode at 1000 rpm and
  2 bar BMEP: firing order 1-5-3-6-2-4 (a TDC every 120 deg), the rear bank of three
  (cylinders 4, 5, 6) deactivated on intake manifold 2, the collector and the three-way
  valve; cylinders 1, 3, 2 fire evenly, 240 deg apart. The base netlist's parts and
  wiring; the engine data, the manifold volumes and the first guesses of the ECU differ.
  `cdasys run models/variants/i6.yaml` runs the MHSG study.

extends: ../lib/engine_base.yaml

engine:
  cylinders: 6
  firing_order: [1, 5, 3, 6, 2, 4]
  deactivated: [4, 5, 6]
  mode: cda

parameters:
  speed: 1000 rpm
  bmep: 2 bar

components:
  # three cylinders on each manifold, 1.5 x the four-cylinder's volume
  manifold1: {params: {V: 1.35 l}}
  manifold2: {params: {V: 1.35 l}}
  collector14: {params: {V: 0.6 l}}
  exhaust: {params: {V: 1.2 l}}
  crank: {params: {J: 0.18 kg*m^2}}
  mhsg_ctrl: {params: {I_eff: 0.18 kg*m^2}}
  ecu: {params: {fuel_start: 15 mg, throttle_start: 10 deg}}

study:
  type: mhsg
  controller: mhsg_ctrl
  methods: [none, general, limit_aware]
