# expect: experiment.crank 'fix.flange.phi' is not a state of the model
# line: 11
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
  fix: {type: Fixed}
  k: {type: Spring, params: {c: 1 N*m/rad}}
connections:
  - [src.flange, J1.flange_a, k.flange_a]
  - [k.flange_b, fix.flange]
experiment: {domain: crank, crank: fix.flange.phi, cycles: 2}
