description: >
  A scheduled mode switch in one run at 1000 rpm and 2 bar BMEP: four cylinders, then
  cylinder deactivation from cycle 12 (intake manifold valve closes, three-way valve to
  recirculation, no fuel and no spark in cylinders 1 and 4), then back to four cylinders
  from cycle 28. The throttle loop restores the BMEP after each switch; the MHSG
  controller stays active through the switches. `cdasys run models/mode_switch.yaml`
  runs it without and with the MHSG controllers and reports the transition indices
  (torque dip or bump, cycles until the mean torque and the torque deviation settle).

extends: normal.yaml

engine: {switch_cycles: [12, 28]}

experiment:
  cycles: 44

study:
  type: mhsg
  controller: mhsg_ctrl
  # general+schedule: the general target with the next cycle's torque from the firing
  # schedule where a cylinder's event changes kind (components/mhsg/prediction.py)
  methods: [none, general, general+schedule]

plots:
  - {title: BMEP through the switches, x: angle, y: [ecu.BMEP], unit: bar, file: bmep_switch.png}
  - {title: Valves, x: angle, y: [manifold_valve.opening, three_way.x], file: valves.png}
  - {title: Intake pressures, x: angle, y: [manifold1.p, manifold2.p], unit: bar, file: manifold_switch.png}
  - {title: Brake torque, x: angle, y: [brake.tau], file: brake_torque.png}
