# expect: parameters a -> b -> a refer to each other in a circle
# line: 4
parameters:
  a: $b
  b: $a
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: $a}}
connections:
  - [src.flange, J1.flange_a]
