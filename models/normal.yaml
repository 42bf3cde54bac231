description: >
  The paper's engine in four-cylinder mode at 1000 rpm and 2 bar BMEP: the base netlist
  (models/lib/engine_base.yaml) with the intake manifold valve open, the three-way
  exhaust valve to the main exhaust, all cylinders firing.

extends: lib/engine_base.yaml

parameters:
  speed: 1000 rpm
  bmep: 2 bar
  p_int: 0.3 bar

components:
  ecu: {params: {mode: 4, throttle_start: 4.7 deg}}
  manifold_valve: {params: {opening_start: 1}}
  three_way: {params: {x_start: 0}}
