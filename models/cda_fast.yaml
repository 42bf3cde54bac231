description: >
  HIL class: the CDA engine at 1000 rpm, 2 bar with the MHSG and the paper's controller,
  its cylinders replaying the detailed engine's pressure traces there (models/cda.yaml,
  traces in models/lib/hil_traces_1000rpm.yaml; the crank train, MHSG, battery,
  dynamometer and controller as in the detailed model). For controller iteration and
  real-time use; valid at the operating point of its traces (docs/mhsg.md, HIL class).

extends: lib/hil_traces_1000rpm.yaml
