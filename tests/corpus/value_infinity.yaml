# expect: 'Infinity kg*m^2' is not a finite number
# line: 5
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: Infinity kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
