# exit: 0
# warn: experiment.output_angle is not used: it is a crank-domain setting
# line: 9
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
experiment: {stop_time: 1 s, output_angle: 1 deg}
