# expect: 's1.mass.flange_c': s1.mass (Inertia) has no port 'flange_c'
# line: 2
# file: lib/segment.yaml
# the exposed port flange_b names an inner port that does not exist: an error in the
# subsystem file (lib/segment.yaml line 2) although no connection uses it
subsystems: {Segment: lib/segment.yaml}
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  s1: {type: Segment}
connections:
  - [src.flange, s1.flange_a]
