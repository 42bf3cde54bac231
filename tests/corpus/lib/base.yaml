components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
  spring: {type: Spring, params: {c: 100 N*m/rad}}
  J2: {type: Inertia, params: {J: 1 kg*m^2}}
  tank: {type: Volume, params: {V: 1 l, medium: air_const}}
  o: {type: Orifice, params: {A: 1 mm^2, medium: air_const}}
  amb: {type: Ambient, params: {medium: air_const}}
connections:
  - [src.flange, J1.flange_a]
  - [J1.flange_b, spring.flange_a]
  - [spring.flange_b, J2.flange_a]
  - [tank.ports.1, o.port_a]
  - [o.port_b, amb.ports.1]
experiment: {stop_time: 0.1 s}
