# expect: firing_order lists cylinder 3 twice
# line: 6
# bad engine data: a firing order with a duplicate cylinder
extends: ../../models/lib/engine_base.yaml
engine:
  firing_order: [1, 3, 3, 2]
