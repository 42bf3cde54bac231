# expect: tdc has 2 angles for 3 cylinders
# line: 8
# bad engine data: a table of angles of the wrong length
extends: ../../models/lib/engine_base.yaml
engine:
  cylinders: 3
  firing_order: null
  tdc: "[0, 240] deg"
  deactivated: [1]
