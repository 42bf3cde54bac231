description: >
  HIL class: the crank train, the 48V MHSG on its pulley, the battery, the dynamometer and
  the MHSG controller of models/lib/engine_base.yaml (the same components and values),
  with cylinders that replay pressure traces (PressureTraceCylinder) instead of the gas
  path, the ECU and the combustion. A file that extends this one gives the traces, one
  per cylinder (`python -m cdasys.systems.studies.hil_traces`), and the speed they were
  computed at.

engine:
  cylinders: 4
  firing_order: [1, 3, 4, 2]
  deactivated: [1, 4]
  mode: cda

parameters:
  speed: 1000 rpm

components:
  "cyl{all}": {type: PressureTraceCylinder, params: {theta_tdc: "{tdc}"}}
  crank: {type: Inertia, params: {J: 0.12 kg*m^2}, start: {w: $speed}}
  friction: {type: ChenFlynnFriction}
  brake: {type: TorqueSensor}
  pulley: {type: Pulley, params: {ratio: 2.67}}
  rotor: {type: Inertia, params: {J: 0.005 kg*m^2}}
  mhsg: {type: MHSG}
  battery: {type: Battery}
  ground: {type: Ground}
  angle: {type: AngleSensor}
  # HIL: the pressures sampled every 2 crank degrees, the set-point a 2 deg table (the
  # detailed model: 0.5 deg, 1440 values)
  mhsg_cmd: {type: ProfileSource, params: {n: 360, delay: 2 ms, unit: N*m}}
  mhsg_ctrl:
    type: MHSGController
    params: {period: 720 deg, resolution: 2 deg, n: 360, method: paper, I_eff: 0.12 kg*m^2,
             tau: 3 ms, T_d: 2 ms}
  output: {type: TorqueSensor}
  shaft: {type: SpringDamper, params: {c: 2e5 N*m/rad, d: 200 N*m*s/rad}}
  dyno: {type: ConstantSpeed, params: {w_fixed: $speed}}
  tach: {type: SpeedSensor}
  monitor: {type: CycleMonitor, params: {period: 720 deg}}

connections:
  - [crank.flange_a, "cyl{all}.flange", friction.flange, tach.flange]
  - [crank.flange_b, brake.flange_a, angle.flange]
  - [brake.flange_b, pulley.flange_crank, output.flange_a]
  - [pulley.flange_mhsg, rotor.flange_a]
  - [rotor.flange_b, mhsg.flange]
  - [mhsg.p, battery.p]
  - [mhsg.n, battery.n, ground.p]
  - [output.flange_b, shaft.flange_a]
  - [shaft.flange_b, dyno.flange]
  - [tach.w, monitor.w]
  - [monitor.PcylMax, friction.PcylMax]
  - [monitor.N_mean, friction.N_mean]
  - ["cyl{i}.p_cyl", "monitor.p.{i}", "mhsg_ctrl.p.{i}"]
  - [tach.w, mhsg_ctrl.w, mhsg_cmd.w]
  - [mhsg_ctrl.profile, mhsg_cmd.table]
  - [angle.phi, mhsg_cmd.angle]
  - [mhsg_cmd.y, mhsg.tau_ref]

experiment:
  domain: crank
  crank: crank.phi
  cycles: 50
  compiled: true
  output_angle: 2 deg
  # HIL: rtol 1e-3 (the detailed model: 1e-6); TD, PP, IMEP and PcylMax within 3 % of
  # the detailed model's at 1000 and 3000 rpm, 2 bar (benchmarks/bench_engine.py --hil)
  rtol: 1e-3
  atol: 1e-5
  # CVODE in C on the compiled functions (solver/cvode_c.py; SUNDIALS from Debian's
  # libsundials-dev, else CasADi's CVODES with a warning): 2.0 against 4.5 ms a cycle
  solver: cvode_c
  outputs: [cyl*.p, cyl*.tau, crank.w, brake.tau, output.tau, friction.tau, mhsg.tau_m,
            mhsg.tau_ref, mhsg.T_lim, mhsg.P_el, mhsg_cmd.y, battery.SOC, monitor.PcylMax]

# `cdasys run` of a HIL model (models/cda_fast.yaml): the engine without and with the
# paper's controller (the limit-aware QP needs n, the set-point's values per cycle, a
# multiple of 4 n_cyl = 16: the detailed model's 1440 is, the HIL's 360 is not)
study:
  type: mhsg
  controller: mhsg_ctrl
  methods: [none, paper]
