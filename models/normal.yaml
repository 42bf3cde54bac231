description: >
  The 1.6 L GDI inline-4 of Jeong et al. (Energies 2021) in four-cylinder mode, at
  1000 rpm and 2 bar BMEP: throttle -> intake manifold 1 (cylinders 2, 3) -> intake
  manifold valve (open) -> intake manifold 2 (cylinders 1, 4); exhaust manifold and
  tailpipe; crank with Chen-Flynn friction, a torque sensor (brake torque) and a
  dynamometer holding the speed through a shaft. Firing order 1-3-4-2.

subsystems:
  CylinderUnit: lib/cylinder_unit.yaml

parameters:
  speed: 1000 rpm
  bmep: 2 bar

components:
  ambient: {type: Ambient, params: {p: 1.01325 bar, T: 298 K, nPorts: 2}}
  throttle: {type: Throttle, params: {D: 48 mm}}
  manifold1: {type: Volume, params: {V: 0.9 l, p_start: 0.45 bar, T_start: 310 K, Xi_start: [0, 0]}}
  manifold_valve: {type: CommandedValve, params: {A_open: 12 cm^2}}
  valve_cmd: {type: Constant, params: {k: 1}}
  manifold2: {type: Volume, params: {V: 0.9 l, p_start: 0.45 bar, T_start: 310 K, Xi_start: [0, 0]}}
  cyl1: {type: CylinderUnit, params: {theta_tdc: 0 deg}}
  cyl2: {type: CylinderUnit, params: {theta_tdc: 540 deg}}
  cyl3: {type: CylinderUnit, params: {theta_tdc: 180 deg}}
  cyl4: {type: CylinderUnit, params: {theta_tdc: 360 deg}}
  exhaust: {type: Volume, params: {V: 0.8 l, p_start: 1.05 bar, T_start: 800 K, Xi_start: [0, 1]}}
  tailpipe: {type: Orifice, params: {A: 12 cm^2, Cd: 0.7}}
  crank: {type: Inertia, params: {J: 0.12 kg*m^2}, start: {w: $speed}}
  friction: {type: ChenFlynnFriction, params: {V_d: 1.58 l}}
  brake: {type: TorqueSensor}
  shaft: {type: SpringDamper, params: {c: 20000 N*m/rad, d: 30 N*m*s/rad}}
  dyno: {type: ConstantSpeed, params: {w_fixed: $speed}}
  tach: {type: SpeedSensor}
  vvt_in: {type: Constant, params: {k: 10 deg}}
  vvt_ex: {type: Constant, params: {k: 0 deg}}
  map1: {type: PressureSensor}
  map2: {type: PressureSensor}
  monitor: {type: CycleMonitor, params: {period: 720 deg}}
  ecu:
    type: EngineControl
    params: {period: 720 deg, V_d: 1.58 l, BMEP_target: $bmep, fuel_start: 9 mg,
             throttle_start: 5.5 deg, stop_when_converged: true,
             spark_table: "[17.5, 14, 23, 20] deg"}

connections:
  # air path
  - [ambient.ports.1, throttle.port_a]
  - [throttle.port_b, manifold1.ports.1]
  - [manifold1.ports.2, cyl2.intake]
  - [manifold1.ports.3, cyl3.intake]
  - [manifold1.ports.4, manifold_valve.port_a]
  - [manifold_valve.port_b, manifold2.ports.1]
  - [manifold2.ports.2, cyl1.intake]
  - [manifold2.ports.3, cyl4.intake]
  - [manifold1.ports.5, map1.port]
  - [manifold2.ports.4, map2.port]
  - [valve_cmd.y, manifold_valve.command]
  - [cyl1.exhaust, exhaust.ports.1]
  - [cyl2.exhaust, exhaust.ports.2]
  - [cyl3.exhaust, exhaust.ports.3]
  - [cyl4.exhaust, exhaust.ports.4]
  - [exhaust.ports.5, tailpipe.port_a]
  - [tailpipe.port_b, ambient.ports.2]
  # crank train and load bench
  - [crank.flange_a, cyl1.crank, cyl2.crank, cyl3.crank, cyl4.crank, friction.flange, tach.flange]
  - [crank.flange_b, brake.flange_a]
  - [brake.flange_b, shaft.flange_a]
  - [shaft.flange_b, dyno.flange]
  # control
  - [vvt_in.y, cyl1.vvt_in, cyl2.vvt_in, cyl3.vvt_in, cyl4.vvt_in]
  - [vvt_ex.y, cyl1.vvt_ex, cyl2.vvt_ex, cyl3.vvt_ex, cyl4.vvt_ex]
  - [ecu.throttle, throttle.angle]
  - [ecu.spark, cyl1.spark, cyl2.spark, cyl3.spark, cyl4.spark]
  - [ecu.fuel.1, cyl1.fuel]
  - [ecu.fuel.2, cyl2.fuel]
  - [ecu.fuel.3, cyl3.fuel]
  - [ecu.fuel.4, cyl4.fuel]
  - [ecu.deac.1, cyl1.deac]
  - [ecu.deac.2, cyl2.deac]
  - [ecu.deac.3, cyl3.deac]
  - [ecu.deac.4, cyl4.deac]
  - [cyl1.air, ecu.air.1]
  - [cyl2.air, ecu.air.2]
  - [cyl3.air, ecu.air.3]
  - [cyl4.air, ecu.air.4]
  - [brake.tau, ecu.torque]
  - [map2.p, ecu.map.1, ecu.map.4]
  - [map1.p, ecu.map.2, ecu.map.3]
  - [tach.w, ecu.w, monitor.w]
  - [cyl1.p_cyl, monitor.p.1]
  - [cyl2.p_cyl, monitor.p.2]
  - [cyl3.p_cyl, monitor.p.3]
  - [cyl4.p_cyl, monitor.p.4]
  - [monitor.PcylMax, friction.PcylMax]
  - [monitor.N_mean, friction.N_mean]

experiment:
  domain: crank
  crank: crank.phi
  cycles: 80
  compiled: true
  output_angle: 0.5 deg
  rtol: 1e-6
  atol: 1e-8
  outputs: [cyl*.cyl.p, cyl*.cyl.V, cyl*.cyl.T, cyl*.cyl.x_b, cyl*.valve_*.m_flow, manifold*.p,
            exhaust.p, throttle.m_flow, brake.tau, crank.w, friction.tau, ecu.*, monitor.*]

report:
  brake_torque: brake.tau
  speed: crank.w
  intake_pressure: [manifold1.p, manifold2.p]

plots:
  - {title: Intake and exhaust pressures, x: angle, y: [manifold1.p, manifold2.p, exhaust.p], unit: bar, file: manifolds.png}
  - {title: Throttle loop, x: angle, y: [ecu.BMEP], unit: bar, file: bmep_loop.png}
