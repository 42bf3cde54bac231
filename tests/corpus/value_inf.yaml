# expect: 'inf' is not a finite number
# line: 5
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: .inf}}
connections:
  - [src.flange, J1.flange_a]
