# expect: the exponent 1099511627776 is too large
# line: 6
parameters: {m: 2 kg}
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: $m * 1 m^2 * 2 ** 2 ** 40}}
connections:
  - [src.flange, J1.flange_a]
