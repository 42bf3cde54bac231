description: >
  The paper's engine in four-cylinder mode at 1000 rpm and 2 bar BMEP: the base netlist
  (models/lib/engine_base.yaml) in its mode all: the intake manifold valve open, the
  three-way exhaust valve to the main exhaust, all cylinders firing. The same engine in
  CDA mode is `--set engine.mode=cda` (exactly models/cda.yaml's engine).

extends: lib/engine_base.yaml

engine: {mode: all}

parameters:
  speed: 1000 rpm
  bmep: 2 bar
