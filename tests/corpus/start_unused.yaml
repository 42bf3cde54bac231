# exit: 0
# warn: the start value J2.w = 5 rad/s is not used: J2.w is not a state
# line: 8
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 1 kg*m^2}}
  g: {type: IdealGear, params: {ratio: 2}}
  J2: {type: Inertia, params: {J: 1 kg*m^2}, start: {w: 5 rad/s}}
connections:
  - [src.flange, J1.flange_a]
  - [J1.flange_b, g.flange_a]
  - [g.flange_b, J2.flange_a]
