# expect: library harmless.py not imported: --safe runs no Python code of a netlist
# args: --safe
# line: 4
library: [lib/harmless.py]
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
experiment: {stop_time: 0.1 s}
