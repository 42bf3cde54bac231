# expect: 'masss.J': the subsystem instance s1 has no component 'masss' (did you mean 'mass'?)
# line: 6
subsystems: {Segment: lib/good_segment.yaml}
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  s1: {type: Segment, params: {masss.J: 5 kg*m^2}}
connections:
  - [src.flange, s1.flange_a]
