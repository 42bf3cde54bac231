parameters: {J: 0.01 kg*m^2}
ports: {flange_a: mass.flange_a, flange_b: mass.flange_c}
components:
  mass: {type: Inertia, params: {J: $J}}
