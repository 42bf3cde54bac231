# expect: parameter mode: 3 is not one of 4, 2
# where: --set ecu.mode
# set: ecu.mode=3
# the engine netlist: checked up to the build of its components, fast
extends: ../../models/normal.yaml
