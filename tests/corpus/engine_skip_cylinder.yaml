# expect: skip_fire: fire names cylinder 7, which does not exist
# line: 6
# bad engine data: a skip-fire pattern naming a cylinder the engine does not have
extends: ../../models/lib/engine_base.yaml
engine:
  skip_fire: {from: 4, fire: [[1, 2, 3, 4], [2, 7]]}
