# expect: the exponent 387420489 is too large
# line: 5
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 9**9**9 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
