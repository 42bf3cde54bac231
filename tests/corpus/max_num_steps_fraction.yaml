# expect: experiment.max_num_steps must be a whole number
# line: 8
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
experiment: {stop_time: 1 s, max_num_steps: 2.5}
