# expect: step (Step), parameter unit: unknown unit 'inf'
# line: 4
components:
  step: {type: Step, params: {height: 1, unit: inf}}
  torque: {type: Torque}
  J1: {type: Inertia, params: {J: 1 kg*m^2}}
connections:
  - [step.y, torque.tau]
  - [torque.flange, J1.flange_a]
