# expect: no set of cylinders 'deactived'
# line: 7
# a connection repeated over a set of cylinders that does not exist
extends: ../../models/lib/engine_base.yaml
connections:
  - [ecu.spark, cyl1.spark]
  - {for: deactived, connect: ["cyl{i}.air", "ecu.air.{i}"]}
