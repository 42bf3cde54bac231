subsystems: {L: bomb3.yaml}
components:
  x0: {type: L}
  x1: {type: L}
  x2: {type: L}
  x3: {type: L}
  x4: {type: L}
  x5: {type: L}
  x6: {type: L}
  x7: {type: L}
  x8: {type: L}
  x9: {type: L}
