# expect: 'heavy stuff' is not a number with a unit
# line: 5
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: "heavy\nstuff"}}
connections:
  - [src.flange, J1.flange_a]
