# expect: the start values conflict: J2.w = 2 rad/s cannot hold with J1.w = 1 rad/s
# line: 6
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 1 kg*m^2}, start: {w: 1 rad/s}}
  J2: {type: Inertia, params: {J: 1 kg*m^2}, start: {w: 2 rad/s}}
connections:
  - [src.flange, J1.flange_a]
  - [J1.flange_b, J2.flange_a]
