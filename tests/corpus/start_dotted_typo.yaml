# expect: 'mas.w': the subsystem instance s1 has no component 'mas' (did you mean 'mass'?)
# line: 6
subsystems: {Segment: lib/good_segment.yaml}
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  s1: {type: Segment, start: {mas.w: 5 rad/s}}
connections:
  - [src.flange, s1.flange_a]
