# expect: tdc gives cylinders 2 and 3 the same firing TDC (240 deg)
# line: 8
# bad engine data: two cylinders at the same firing angle
extends: ../../models/lib/engine_base.yaml
engine:
  cylinders: 3
  firing_order: null
  tdc: "[0, 240, 240] deg"
  deactivated: [1]
