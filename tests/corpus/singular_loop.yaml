# expect: the algebraic loop through add (Add), gain (Gain) is singular
# line: 6
# y = 2 + 1*y through Add and Gain: passed check, failed at run time blaming the inertia
components:
  c: {type: Constant, params: {k: 2 N*m}}
  add: {type: Add, params: {unit: N*m}}
  gain: {type: Gain, params: {u_unit: N*m, y_unit: N*m, k: 1}}
  torque: {type: Torque}
  J: {type: Inertia, params: {J: 1 kg*m^2}}
connections:
  - [c.y, add.u1]
  - [add.y, gain.u, torque.tau]
  - [gain.y, add.u2]
  - [torque.flange, J.flange_a]
