description: >
  The complete 1.6 L GDI inline-4 of Jeong et al. (Energies 2021, Fig. 1 and Table 1) as
  one base netlist: 48V e-supercharger with bypass, intercooler, throttle, intake manifold
  1 (cylinders 2, 3), intake manifold valve, intake manifold 2 (cylinders 1, 4), exhaust
  collector of cylinders 1 and 4 with the three-way exhaust valve (to the main exhaust, or
  back to manifold 2), main exhaust with HP-EGR (cooler, valve) to manifold 1 and the
  tailpipe; crank with Chen-Flynn friction, brake torque sensor, shaft and dynamometer;
  ECU and cycle monitor. The mode (4 or 2 cylinders) and the operating point are set by
  the overlays models/normal.yaml and models/cda.yaml. Firing order 1-3-4-2.

subsystems:
  CylinderUnit: cylinder_unit.yaml

parameters:
  speed: 1000 rpm
  bmep: 2 bar
  p_int: {default: 0.35 bar, description: start value of the intake pressures}

components:
  ambient: {type: Ambient, params: {p: 1.01325 bar, T: 298 K}}
  # boosting and charge air
  supercharger: {type: ElectricSupercharger}
  bypass: {type: CommandedValve, params: {A_open: 15 cm^2, opening_start: 1}}
  charge1: {type: Volume, params: {V: 1 l, p_start: 1 bar, T_start: 300 K, Xi_start: [0, 0]}}
  intercooler: {type: HeatExchanger, params: {A: 20 cm^2, eff: 0.8}}
  charge2: {type: Volume, params: {V: 1 l, p_start: 1 bar, T_start: 300 K, Xi_start: [0, 0]}}
  throttle: {type: Throttle, params: {D: 48 mm}}
  maf: {type: MassFlowSensor}
  # intake manifolds
  manifold1: {type: Volume, params: {V: 0.9 l, p_start: $p_int, T_start: 310 K, Xi_start: [0, 0]}}
  manifold_valve: {type: CommandedValve, params: {A_open: 12 cm^2}}
  # meters on the boundary of the deactivated cylinders' loop (its mass, species and
  # energy accounts: report: groups: cda_loop)
  loop_meter_in: {type: MassFlowSensor}
  loop_meter_ex: {type: MassFlowSensor}
  manifold2: {type: Volume, params: {V: 0.9 l, p_start: $p_int, T_start: 310 K, Xi_start: [0, 0]}}
  map1: {type: PressureSensor}
  map2: {type: PressureSensor}
  # cylinders
  cyl1: {type: CylinderUnit, params: {theta_tdc: 0 deg}}
  cyl2: {type: CylinderUnit, params: {theta_tdc: 540 deg}}
  cyl3: {type: CylinderUnit, params: {theta_tdc: 180 deg}}
  cyl4: {type: CylinderUnit, params: {theta_tdc: 360 deg}}
  # exhaust
  collector14: {type: Volume, params: {V: 0.4 l, p_start: 1.05 bar, T_start: 800 K, Xi_start: [0, 1]}}
  three_way: {type: ThreeWayValve, params: {A: 10 cm^2}}
  exhaust: {type: Volume, params: {V: 0.8 l, p_start: 1.05 bar, T_start: 800 K, Xi_start: [0, 1]}}
  tailpipe: {type: Orifice, params: {A: 12 cm^2, Cd: 0.7}}
  # HP-EGR
  egr_in_meter: {type: MassFlowSensor}
  egr_cooler: {type: HeatExchanger, params: {A: 3 cm^2, eff: 0.85}}
  egr_pipe: {type: Volume, params: {V: 0.2 l, p_start: 1 bar, T_start: 400 K, Xi_start: [0, 1]}}
  egr_valve: {type: CommandedValve, params: {A_open: 2 cm^2, opening_start: 0}}
  egr_meter: {type: MassFlowSensor}
  # crank train and load bench
  crank: {type: Inertia, params: {J: 0.12 kg*m^2}, start: {w: $speed}}
  friction: {type: ChenFlynnFriction, params: {V_d: 1.58 l}}
  brake: {type: TorqueSensor}
  # 48V MHSG on the crank pulley, downstream of the brake torque sensor: the output
  # torque is brake + ratio * T_m (minus the rotor's inertia torque)
  pulley: {type: Pulley, params: {ratio: 2.67}}
  rotor: {type: Inertia, params: {J: 0.005 kg*m^2}}
  mhsg: {type: MHSG}
  battery: {type: Battery}
  ground: {type: Ground}
  angle: {type: AngleSensor}
  mhsg_cmd: {type: ProfileSource, params: {n: 1440, delay: 2 ms, unit: N*m}}
  mhsg_ctrl:
    type: MHSGController
    params: {period: 720 deg, resolution: 0.5 deg, method: none, I_eff: 0.12 kg*m^2,
             tau: 3 ms, T_d: 2 ms}
  output: {type: TorqueSensor}
  # a stiff, damped coupling: the dynamometer holds the speed of the operating point
  # (its torsional mode, 205 Hz, above the engine orders that matter)
  shaft: {type: SpringDamper, params: {c: 2e5 N*m/rad, d: 200 N*m*s/rad}}
  dyno: {type: ConstantSpeed, params: {w_fixed: $speed}}
  tach: {type: SpeedSensor}
  # control
  monitor: {type: CycleMonitor, params: {period: 720 deg}}
  ecu:
    type: EngineControl
    params:
      period: 720 deg
      V_d: 1.58 l
      BMEP_target: $bmep
      fuel_start: 9 mg
      throttle_start: 5 deg
      stop_when_converged: true
      # Operating-point tables over speed (rows) x BMEP (columns), as the paper fixes
      # EGR, VVT, spark and intercooler set-points per point (it gives no values). At
      # 1000 rpm, 2 bar: spark from an MBT sweep of this model (tests/test_engine_model.py,
      # benchmarks/mbt_sweep.py), throttle from converged runs. Elsewhere: estimates
      # (MBT advance grows with speed and falls with load), to be calibrated.
      op_speeds: "[1000, 2000, 3000] rpm"
      op_bmeps: "[2, 4, 6, 8] bar"
      spark_table: "[17.5, 15, 12, 10,  21, 18, 15, 13,  24, 21, 18, 16] deg"
      spark_table_cda: "[17.5, 14, 12, 10,  21, 17, 15, 13,  24, 20, 18, 16] deg"
      egr_table: "[0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0]"
      egr_table_cda: "[0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0]"
      vvt_in_table: "[10, 10, 5, 0,  10, 10, 5, 0,  10, 10, 5, 0] deg"
      vvt_in_table_cda: "[10, 10, 5, 0,  10, 10, 5, 0,  10, 10, 5, 0] deg"
      vvt_ex_table: "[0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0] deg"
      vvt_ex_table_cda: "[0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0] deg"
      T_ic_table: "[40, 40, 40, 40,  40, 40, 40, 40,  40, 40, 40, 40] degC"
      T_ic_table_cda: "[40, 40, 40, 40,  40, 40, 40, 40,  40, 40, 40, 40] degC"
      boost_table: "[0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0] rpm"
      # CDA above about 5.4 bar (2000 rpm) needs boost: 2000 rpm, 6 bar took 34 200 rpm
      boost_table_cda: "[0, 0, 20000, 45000,  0, 0, 34000, 50000,  0, 0, 34000, 50000] rpm"
      throttle_table: "[4.8, 9, 16, 30,  6, 11, 18, 30,  7, 12, 20, 30] deg"
      throttle_table_cda: "[4.4, 9, 85, 85,  5.5, 11, 85, 85,  6.5, 12, 85, 85] deg"

connections:
  # air path
  - [ambient.ports.1, supercharger.port_a]
  - [ambient.ports.2, bypass.port_a]
  - [supercharger.port_b, charge1.ports.1]
  - [bypass.port_b, charge1.ports.2]
  - [charge1.ports.3, intercooler.port_a]
  - [intercooler.port_b, charge2.ports.1]
  - [charge2.ports.2, throttle.port_a]
  - [throttle.port_b, maf.port_a]
  - [maf.port_b, manifold1.ports.1]
  - [manifold1.ports.2, cyl2.intake]
  - [manifold1.ports.3, cyl3.intake]
  - [manifold1.ports.4, loop_meter_in.port_a]
  - [loop_meter_in.port_b, manifold_valve.port_a]
  - [manifold1.ports.5, map1.port]
  - [manifold_valve.port_b, manifold2.ports.1]
  - [manifold2.ports.2, cyl1.intake]
  - [manifold2.ports.3, cyl4.intake]
  - [manifold2.ports.4, map2.port]
  # exhaust and the three-way valve
  - [cyl1.exhaust, collector14.ports.1]
  - [cyl4.exhaust, collector14.ports.2]
  - [collector14.ports.3, three_way.inlet]
  - [three_way.out_a, loop_meter_ex.port_a]
  - [loop_meter_ex.port_b, exhaust.ports.1]
  - [three_way.out_b, manifold2.ports.5]
  - [cyl2.exhaust, exhaust.ports.2]
  - [cyl3.exhaust, exhaust.ports.3]
  - [exhaust.ports.4, tailpipe.port_a]
  - [tailpipe.port_b, ambient.ports.3]
  # HP-EGR from the main exhaust to manifold 1
  - [exhaust.ports.5, egr_in_meter.port_a]
  - [egr_in_meter.port_b, egr_cooler.port_a]
  - [egr_cooler.port_b, egr_pipe.ports.1]
  - [egr_pipe.ports.2, egr_valve.port_a]
  - [egr_valve.port_b, egr_meter.port_a]
  - [egr_meter.port_b, manifold1.ports.6]
  # crank train and load bench
  - [crank.flange_a, cyl1.crank, cyl2.crank, cyl3.crank, cyl4.crank, friction.flange, tach.flange]
  - [crank.flange_b, brake.flange_a, angle.flange]
  - [brake.flange_b, pulley.flange_crank, output.flange_a]
  - [pulley.flange_mhsg, rotor.flange_a]
  - [rotor.flange_b, mhsg.flange]
  - [mhsg.p, battery.p]
  - [mhsg.n, battery.n, ground.p]
  - [output.flange_b, shaft.flange_a]
  - [shaft.flange_b, dyno.flange]
  # control
  - [ecu.throttle, throttle.angle]
  - [ecu.spark, cyl1.spark, cyl2.spark, cyl3.spark, cyl4.spark]
  - [ecu.vvt_in, cyl1.vvt_in, cyl2.vvt_in, cyl3.vvt_in, cyl4.vvt_in]
  - [ecu.vvt_ex, cyl1.vvt_ex, cyl2.vvt_ex, cyl3.vvt_ex, cyl4.vvt_ex]
  - [ecu.fuel.1, cyl1.fuel]
  - [ecu.fuel.2, cyl2.fuel]
  - [ecu.fuel.3, cyl3.fuel]
  - [ecu.fuel.4, cyl4.fuel]
  - [ecu.deac.1, cyl1.deac]
  - [ecu.deac.2, cyl2.deac]
  - [ecu.deac.3, cyl3.deac]
  - [ecu.deac.4, cyl4.deac]
  - [ecu.egr_valve, egr_valve.command]
  - [ecu.T_ic, intercooler.T_coolant]
  - [ecu.boost_speed, supercharger.speed]
  - [ecu.bypass, bypass.command]
  - [ecu.manifold_valve, manifold_valve.command]
  - [ecu.three_way, three_way.command]
  - [cyl1.air, ecu.air.1]
  - [cyl2.air, ecu.air.2]
  - [cyl3.air, ecu.air.3]
  - [cyl4.air, ecu.air.4]
  - [map2.p, ecu.map.1, ecu.map.4]
  - [map1.p, ecu.map.2, ecu.map.3]
  - [maf.m_flow, ecu.air_flow]
  - [egr_meter.m_flow, ecu.egr_flow]
  - [brake.tau, ecu.torque]
  - [tach.w, ecu.w, monitor.w]
  - [cyl1.p_cyl, monitor.p.1]
  - [cyl2.p_cyl, monitor.p.2]
  - [cyl3.p_cyl, monitor.p.3]
  - [cyl4.p_cyl, monitor.p.4]
  - [monitor.PcylMax, friction.PcylMax]
  - [monitor.N_mean, friction.N_mean]
  # MHSG control: pressure sensors every 0.5 deg, a set-point profile per cycle
  - [cyl1.p_cyl, mhsg_ctrl.p.1]
  - [cyl2.p_cyl, mhsg_ctrl.p.2]
  - [cyl3.p_cyl, mhsg_ctrl.p.3]
  - [cyl4.p_cyl, mhsg_ctrl.p.4]
  - [tach.w, mhsg_ctrl.w, mhsg_cmd.w]
  - [mhsg_ctrl.profile, mhsg_cmd.table]
  - [angle.phi, mhsg_cmd.angle]
  - [mhsg_cmd.y, mhsg.tau_ref]

experiment:
  domain: crank
  crank: crank.phi
  cycles: 80
  compiled: true
  output_angle: 0.5 deg
  # tolerances: rtol on every state, atol on the states scaled by their nominal values;
  # the indices within 0.5 % of rtol 1e-9 (benchmarks/bench_engine.py --accuracy), the
  # energy account closed to 1e-5 of the fuel energy (atol 1e-5 gave 4e-4: docs/pipeline.md)
  rtol: 1e-4
  atol: 1e-6
  # The default signals (every one stored lossless on the 0.5 deg grid in results.nc,
  # about 18 MB for a converged run): what the report, the plots and an engine engineer
  # look at first, and every mass of the model (for balances). Ask for more with
  # --set experiment.outputs=... (e.g. '[*]' for every variable): a new selection
  # compiles only the small output library, never the model's right-hand side.
  outputs: [cyl*.cyl.p, cyl*.cyl.T, cyl*.cyl.x_b, cyl*.cyl.m, cyl*.cyl.tau, cyl*.cyl.m_inj,
            cyl*.cyl.m_air_in, cyl*.cyl.deac, cyl*.valve_in.m_flow, cyl*.valve_ex.m_flow,
            cyl*.runner.m, "manifold?.p", "manifold?.m", collector14.p, collector14.m,
            exhaust.p, exhaust.m, "charge?.p", "charge?.m", egr_pipe.m, maf.m_flow,
            maf.m_total, manifold_valve.m_flow, manifold_valve.opening, three_way.m_a,
            three_way.x, ambient.m_out, egr_meter.m_flow, crank.w, brake.tau, output.tau,
            friction.tau, mhsg.tau_m, mhsg.tau_ref, mhsg.T_lim, mhsg.w, mhsg.P_el,
            mhsg_cmd.y, battery.SOC, supercharger.speed, supercharger.P_el,
            supercharger.margin, ecu.throttle, ecu.spark, ecu.fuel*, ecu.BMEP, ecu.egr_rate,
            ecu.mode_out, ecu.egr_valve, ecu.boost_speed, monitor.PcylMax, monitor.N_mean]

report:
  brake_torque: brake.tau
  speed: crank.w
  intake_pressure: [manifold1.p, manifold2.p]
  # volume groups with their own mass and species accounts (systems/accounts.py); the
  # boundary of a group passes through MassFlowSensors
  groups:
    cda_loop: [manifold_valve, manifold2, map2, cyl1, cyl4, collector14, three_way]

plots:
  - {title: Intake and exhaust pressures, ylabel: pressure, x: angle, y: [collector14.p, exhaust.p, manifold1.p, manifold2.p], unit: bar, file: manifolds.png}
  - {title: Control loop, ylabel: BMEP of the last cycle, x: angle, y: [ecu.BMEP], unit: bar, file: bmep_loop.png}
