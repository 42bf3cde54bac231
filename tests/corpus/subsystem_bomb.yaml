# expect: the netlist expands to more than 2000 components
# file: lib/bomb0.yaml
# line: 2
# 10 instances of 10 instances of ... : 10,000 inertias
subsystems: {L: lib/bomb4.yaml}
components:
  top: {type: L}
