# expect: '$m / 0': division by zero
# line: 6
parameters: {m: 2 kg*m^2}
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: $m / 0}}
connections:
  - [src.flange, J1.flange_a]
