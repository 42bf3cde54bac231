# expect: mhsg_ctrl.theta_tdc = [0, 180, 360, 540] deg contradicts the engine data
# line: 11
# bad engine data: a per-cylinder table of a block that does not match the cylinder count
extends: ../../models/lib/engine_base.yaml
engine:
  cylinders: 3
  firing_order: [1, 2, 3]
  deactivated: [1]
components:
  mhsg_ctrl:
    params: {theta_tdc: "[0, 180, 360, 540] deg"}
