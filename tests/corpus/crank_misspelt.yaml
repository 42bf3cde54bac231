# expect: experiment.crank 'J1.phii': J1 has no variable 'phii' (did you mean 'phi'?)
# line: 8
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  J1: {type: Inertia, params: {J: 0.15 kg*m^2}}
connections:
  - [src.flange, J1.flange_a]
experiment: {domain: crank, crank: J1.phii, cycles: 2}
