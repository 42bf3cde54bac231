# expect: experiment.stop_time (1 s) must be after start_time (2 s)
# line: 8
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
experiment: {start_time: 2 s, stop_time: 1 s}
