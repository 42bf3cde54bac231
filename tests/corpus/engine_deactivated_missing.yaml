# expect: deactivated names cylinder 5, which does not exist (the engine has 4 cylinders
# line: 6
# bad engine data: a deactivated cylinder that does not exist
extends: ../../models/lib/engine_base.yaml
engine:
  deactivated: [1, 5]
