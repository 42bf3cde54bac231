description: >
  A variant of the paper's engine as an overlay: without its supercharger and
  intercooler, breathing through the throttle only (docs/topologies.md).

extends: ../lib/engine_base.yaml

remove: [supercharger, bypass, intercooler, charge1]
disconnect:
  - [tailpipe.port_b, ambient.ports.3]
connections:
  - [ambient.ports.1, charge2.ports.1]
  - [tailpipe.port_b, ambient.ports.2]

engine: {mode: all}
components:
  ecu: {params: {throttle_start: 6 deg}}
