components:
  J: {type: Inertia, params: {J: 1 kg*m^2}}
