# expect: the exponent 387420489 is too large
# where: --set J1.J
# set: J1.J=9**9**9 kg*m^2
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
experiment: {stop_time: 0.1 s}
