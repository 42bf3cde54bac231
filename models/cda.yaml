description: >
  The paper's engine in cylinder-deactivation (two-cylinder) mode at 1000 rpm and 2 bar
  BMEP: the base netlist in its mode cda: the intake manifold valve closed, the three-way
  exhaust valve routing the exhaust of the deactivated cylinders 1 and 4 back to intake
  manifold 2, no fuel and no spark in them (built without combustion: they never fire).
  Cylinders 2 and 3 carry the load. The closed loop's leaks and start values are the
  base's modes: cda overlay (models/lib/engine_base.yaml).

extends: lib/engine_base.yaml

engine: {mode: cda}

parameters:
  speed: 1000 rpm
  bmep: 2 bar

# `cdasys run models/cda.yaml`: the engine without and with each MHSG controller
study:
  type: mhsg
  controller: mhsg_ctrl
  methods: [none, paper, limit_aware]
