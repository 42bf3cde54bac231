# expect: start: w on the subsystem instance s1: name the inner component
# line: 6
subsystems: {Segment: lib/good_segment.yaml}
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  s1: {type: Segment, start: {w: 5 rad/s}}
connections:
  - [src.flange, s1.flange_a]
