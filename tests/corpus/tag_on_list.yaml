# expect: the YAML tag 'tag:yaml.org,2002:omap' is not supported
# line: 7
# safe_load refuses no tag here but turns the list into pairs; the line keeper dropped it
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections: !!omap
  - a: [src.flange, J1.flange_a]
