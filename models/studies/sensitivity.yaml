description: >
  How much the MHSG control result at 1000 rpm, 2 bar (CDA) rests on what the paper does
  not give: the MHSG study of models/cda.yaml (no MHSG torque, the paper's controller,
  the limit-aware one, the zero-lag bound) at the low and high end of each assumption's
  range, one at a time, and over the corners of the joint box of the assumptions that
  interact (the loop's two leaks, friction, the MHSG's lag). `cdasys run
  models/studies/sensitivity.yaml`: summary.json (assumptions, ranking, joint),
  tornado_*.png; docs/mhsg.md ("Sensitivity") discusses the result.

extends: ../cda.yaml

study:
  type: sensitivity
  controller: mhsg_ctrl
  methods: [none, paper, limit_aware]
  target: 0.98                  # the paper's TD reduction at 1000 rpm, 2 bar (section 4.5)
  assumptions:
    imv_leak:
      description: leak area of the closed intake manifold valve (manifold 1 <-> loop)
      source: >
        The paper gives no leak data. 0.5-8 mm^2 is an equivalent hole of 0.8-3.2 mm
        diameter against the valve's 12 cm^2 opening (0.04-0.7 %); closed
        electronic throttle bodies of this size are specified at a few kg/h of leak
        air at 0.5 bar of vacuum, about 1-3 mm^2 (our reading of suppliers' data
        sheets; judgment), widened both ways for wear and a valve built for sealing.
      low: {manifold_valve.A_leak: 0.5 mm^2}
      high: {manifold_valve.A_leak: 8 mm^2}
    twv_leak:
      description: leak area of the closed branch of the three-way exhaust valve (loop <-> exhaust)
      source: >
        The paper gives none. The same 0.5-8 mm^2 as the manifold valve (0.05-0.8 % of
        the valve's 10 cm^2): a hot exhaust flap seals worse than an intake valve, so
        the upper end is the likelier (judgment).
      low: {three_way.A_leak: 0.5 mm^2}
      high: {three_way.A_leak: 8 mm^2}
    friction:
      description: constant term C0 of the Chen-Flynn friction, in the engine and in the controller's estimate
      source: >
        FMEP of 1.4-1.6 l four-valve SI engines at 1000-2000 rpm, part load: about
        0.6-1.0 bar (Heywood, Internal Combustion Engine Fundamentals, 2nd ed. 2018,
        ch. 13; Sandoval and Heywood, SAE 2003-01-0725, whose model the default C0
        0.549 bar is fitted to: components/engine/friction_model.py). With the other
        terms (0.235 bar in CDA at 1000 rpm, 2 bar: FMEP 0.784 bar, measured 2026-12-25)
        C0 0.37-0.77 bar spans FMEP 0.6-1.0 bar.
      low: {friction.C0: 0.37 bar, mhsg_ctrl.C0: 0.37 bar}
      high: {friction.C0: 0.77 bar, mhsg_ctrl.C0: 0.77 bar}
    C_DE:
      description: dilution effect multiplier of the turbulent flame model (both firing cylinders)
      source: >
        The paper calibrates C_DE, C_FKG, C_TFS and C_TLS to its engine (section 2.3)
        and gives no values; +-30 % around 1 is our judgment of a fitted multiplier's
        uncertainty.
      low: {cyl2.C_DE: 0.7, cyl3.C_DE: 0.7}
      high: {cyl2.C_DE: 1.3, cyl3.C_DE: 1.3}
    C_FKG:
      description: flame kernel growth multiplier (both firing cylinders)
      source: As C_DE (the paper, section 2.3; +-30 %, judgment).
      low: {cyl2.C_FKG: 0.7, cyl3.C_FKG: 0.7}
      high: {cyl2.C_FKG: 1.3, cyl3.C_FKG: 1.3}
    C_TFS:
      description: turbulent flame speed multiplier (both firing cylinders)
      source: As C_DE (the paper, section 2.3; +-30 %, judgment).
      low: {cyl2.C_TFS: 0.7, cyl3.C_TFS: 0.7}
      high: {cyl2.C_TFS: 1.3, cyl3.C_TFS: 1.3}
    C_TLS:
      description: Taylor length scale multiplier (both firing cylinders)
      source: As C_DE (the paper, section 2.3; +-30 %, judgment).
      low: {cyl2.C_TLS: 0.7, cyl3.C_TLS: 0.7}
      high: {cyl2.C_TLS: 1.3, cyl3.C_TLS: 1.3}
    mhsg_tau:
      description: time constant of the MHSG's torque response (Eq. 8), known to the controller
      source: >
        The paper gives none (Eq. 8). Torque rise times of 48V belt starter-generators
        are a few ms (field-oriented control of a permanent-magnet or claw-pole
        machine: current loops of 1-2 kHz bandwidth, rotor flux a few ms); 1-6 ms
        around the default 3 ms (judgment).
      low: {mhsg.tau_table: "[1, 1] ms", mhsg_ctrl.tau: 1 ms}
      high: {mhsg.tau_table: "[6, 6] ms", mhsg_ctrl.tau: 6 ms}
    mhsg_dead_time:
      description: dead time of the MHSG's set-point path (CAN message, inverter), known to the controller
      source: >
        The paper gives none (Eq. 8). A set-point over CAN at 1-2 ms cycles plus the
        inverter's computation: 0.5-4 ms around the default 2 ms (judgment).
      low: {mhsg_cmd.delay: 0.5 ms, mhsg_ctrl.T_d: 0.5 ms}
      high: {mhsg_cmd.delay: 4 ms, mhsg_ctrl.T_d: 4 ms}
    spark:
      description: spark advance in CDA, 4 deg retarded / advanced from the table's MBT (every table entry)
      source: >
        MBT is a plateau: within about 4 deg of it the torque falls by about 1-2 %
        (Heywood 2018, ch. 9, the MBT and spark-sweep curves), so calibrations sit
        anywhere on it; the retarded end is also the joint spark-retard + MHSG strategy
        (its fuel cost is the BSFC at that end).
      low: {ecu.spark_offset: -4 deg}     # about the tables, whatever they hold
      high: {ecu.spark_offset: 4 deg}
    pulley_ratio:
      description: pulley ratio MHSG / crank, in the drive and in the controller
      source: >
        The paper gives none. Belt starter-generators run at 2.5-3 times the crank
        speed (the machine's speed range against the engine's); 2.3-3.0 around the
        default 2.67 (judgment).
      low: {pulley.ratio: 2.3, mhsg_ctrl.ratio: 2.3}
      high: {pulley.ratio: 3.0, mhsg_ctrl.ratio: 3.0}
  # the assumptions that interact (the loop's charge: both leaks; the fuel of the pulse:
  # friction; the lag): the 2^4 corners of their box
  joint: [imv_leak, twv_leak, friction, mhsg_tau]
