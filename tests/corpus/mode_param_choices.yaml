# expect: parameter mode: 'three' is not one of all, cda
# where: --set ecu.mode
# set: ecu.mode=three
# the engine netlist: checked up to the build of its components, fast
extends: ../../models/normal.yaml
