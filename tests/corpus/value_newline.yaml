# expect: J1 (Inertia), parameter J must be in kg*m^2, not '3 m'
# line: 5
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: "3\n m"}}
connections:
  - [src.flange, J1.flange_a]
