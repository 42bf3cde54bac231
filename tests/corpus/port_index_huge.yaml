# expect: port arrays count from 1 to at most 256
# line: 6
components:
  tank: {type: Volume, params: {V: 1 l, medium: air_const}}
connections:
  - [tank.ports.999999999, tank.ports.1]
