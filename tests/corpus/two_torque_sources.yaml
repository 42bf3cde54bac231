# expect: nothing determines the phi of the node {t1.flange, t2.flange}
# line: 12
# blamed the two Constants before
components:
  c1: {type: Constant, params: {k: 2 N*m}}
  c2: {type: Constant, params: {k: 3 N*m}}
  t1: {type: Torque}
  t2: {type: Torque}
connections:
  - [c1.y, t1.tau]
  - [c2.y, t2.tau]
  - [t1.flange, t2.flange]
