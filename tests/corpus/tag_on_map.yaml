# expect: the YAML tag 'tag:yaml.org,2002:set' is not supported
# line: 4
components:
  src: !!set {type: ConstantTorque}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
