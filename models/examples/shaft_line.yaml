description: >
  Three shaft segments (one subsystem definition used three times) between a torque
  step and a free end inertia; the middle segment is twice as stiff.
subsystems:
  Segment: lib/shaft_segment.yaml
parameters:
  J_seg: 0.02 kg*m^2
components:
  step: {type: Step, params: {height: 20 N*m, start_time: 0.05 s}}
  drive: {type: Torque}
  s1: {type: Segment, params: {J: $J_seg}}
  s2: {type: Segment, params: {J: $J_seg, c: 2 * 5000 N*m/rad}}
  s3: {type: Segment, params: {J: $J_seg, mass.J: 0.03 kg*m^2}}
  tail: {type: Inertia, params: {J: 0.05 kg*m^2}}
connections:
  - [step.y, drive.tau]
  - [drive.flange, s1.flange_a]
  - [s1.flange_b, s2.flange_a]
  - [s2.flange_b, s3.flange_a]
  - [s3.flange_b, tail.flange_a]
experiment: {stop_time: 0.5 s, output_interval: 1 ms}
