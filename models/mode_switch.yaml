description: >
  A scheduled mode switch in one run at 1000 rpm and 2 bar BMEP: four cylinders, then
  cylinder deactivation from cycle 12 (intake manifold valve closes, three-way valve to
  recirculation, no fuel and no spark in cylinders 1 and 4), then back to four cylinders
  from cycle 28. The throttle loop restores the BMEP after each switch; the torque dip or
  bump at the switch shows in brake_torque.png.

extends: normal.yaml

components:
  ecu: {params: {switch_cycles: [12, 28]}}

experiment:
  cycles: 44

plots:
  - {title: BMEP through the switches, x: angle, y: [ecu.BMEP], unit: bar, file: bmep_switch.png}
  - {title: Valves, x: angle, y: [manifold_valve.opening, three_way.x], file: valves.png}
  - {title: Intake pressures, x: angle, y: [manifold1.p, manifold2.p], unit: bar, file: manifold_switch.png}
  - {title: Brake torque, x: angle, y: [brake.tau], file: brake_torque.png}
