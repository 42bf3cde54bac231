# expect: tank (Volume), parameter nPorts must be from 1 to 256, got 100000
# line: 4
components:
  tank: {type: Volume, params: {V: 1 l, medium: air_const, nPorts: 100000}}
  o: {type: Orifice, params: {A: 1 mm^2, medium: air_const}}
  amb: {type: Ambient, params: {medium: air_const}}
connections:
  - [tank.ports.1, o.port_a]
  - [o.port_b, amb.ports.1]
