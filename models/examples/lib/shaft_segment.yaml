description: >
  A subsystem: an inertia with a torsional spring-damper behind it, a reusable segment
  of a shaft line. Used by models/examples/shaft_line.yaml.
parameters:
  J: 0.01 kg*m^2
  c: 5000 N*m/rad
  d: {default: 0.2 N*m*s/rad, description: damping of the segment's compliance}
ports:
  flange_a: mass.flange_a
  flange_b: compliance.flange_b
components:
  mass: {type: Inertia, params: {J: $J}}
  compliance: {type: SpringDamper, params: {c: $c, d: $d}}
connections:
  - [mass.flange_b, compliance.flange_a]
