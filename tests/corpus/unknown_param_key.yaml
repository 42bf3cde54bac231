# expect: parameter m: unknown key 'defualt' (did you mean 'default'?)
# line: 4
parameters:
  m: {defualt: 2 kg}
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
experiment: {stop_time: 0.1 s}
