# expect: the YAML tag '!shaft' is not supported
# line: 4
components:
  src: {type: ConstantTorque, params: !shaft {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
