description: >
  A torque drives three inertias through two ideal gears (ratios 4 and 2.5). The
  inertias are joined rigidly, so the compiler reduces the index (Pantelides, dummy
  derivatives) and keeps one state pair; w1 = 4 w2 = 10 w3 exactly.

components:
  drive: {type: Constant, params: {k: 5 N*m}}
  torque: {type: Torque}
  J1: {type: Inertia, params: {J: 0.01 kg*m^2}}
  gear1: {type: IdealGear, params: {ratio: 4}}
  J2: {type: Inertia, params: {J: 0.05 kg*m^2}}
  gear2: {type: IdealGear, params: {ratio: 2.5}}
  J3: {type: Inertia, params: {J: 0.4 kg*m^2}}
  load: {type: QuadraticSpeedDependentTorque, params: {tau_nominal: 2 N*m, w_nominal: 10 rad/s}}
  w1: {type: SpeedSensor}
  w3: {type: SpeedSensor}

connections:
  - [drive.y, torque.tau]
  - [torque.flange, J1.flange_a, w1.flange]
  - [J1.flange_b, gear1.flange_a]
  - [gear1.flange_b, J2.flange_a]
  - [J2.flange_b, gear2.flange_a]
  - [gear2.flange_b, J3.flange_a]
  - [J3.flange_b, load.flange, w3.flange]

experiment:
  stop_time: 5 s
  output_interval: 10 ms

plots:
  - {title: Speeds, y: [w1.w, J2.w, w3.w], unit: rpm, file: speeds.png}
