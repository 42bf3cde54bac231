description: >
  Skip-fire on the paper's engine at 1000 rpm and 2 bar BMEP: all four cylinders fire
  until cycle 6, then the ECU follows a firing sequence that changes from cycle to cycle:
  all four, then only 2 and 3, and again (cylinders 1 and 4 skip every other cycle: no
  fuel, the valves still work). The schedule is engine data, known to the ECU and to the
  MHSG controller. `cdasys run models/skip_fire.yaml`: the general target with the last
  cycle's torque (the paper's way) against the general target with the next cycle's
  torque from the schedule, and the torque deviation reduction of both.

extends: normal.yaml

engine:
  skip_fire: {from: 6, fire: [[1, 2, 3, 4], [2, 3]]}

components:
  ecu: {params: {stop_when_converged: false}}

experiment:
  cycles: 26

study:
  type: mhsg
  controller: mhsg_ctrl
  methods: [none, general, general+schedule]
