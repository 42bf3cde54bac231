description: >
  One cylinder of the 1.6 L GDI engine with its intake runner and its intake and exhaust
  valves, defined once and used four times (models/normal.yaml). The runner keeps the
  gas that flows back during the valve overlap for its own cylinder. Geometry: paper Table 1. Valves and
  timing: typical of a 72 mm bore 4-valve engine (not given by the paper; unverified).

parameters:
  theta_tdc: {default: 0 deg, description: crank angle of this cylinder's firing TDC}
  bore: 72 mm
  stroke: 97 mm
  rod: 152.2 mm
  cr: 12
  C_DE: 1
  C_FKG: 1
  C_TFS: 1
  C_TLS: 1
  T_wall: 450 K
  medium: engine_gas
  combustion: {default: true, description: "false: a cylinder that never fires in this run (deactivated; one zone, no flame maths)"}
  p_start: 0.5 bar
  T_start: 330 K
  ivo: {default: 350 deg, description: 'intake opening, local (0 = firing TDC)'}
  iv_duration: 230 deg
  evo: {default: 140 deg, description: 'exhaust opening, local'}
  ev_duration: 230 deg
  runner_volume: {default: 0.15 l, description: intake runner and port of the cylinder}

ports:
  intake: runner_entry.port_a
  exhaust: valve_ex.port_b
  crank: cyl.flange
  spark: cyl.spark_advance
  fuel: cyl.m_fuel
  deac: cyl.deac
  vvt_in: valve_in.vvt
  vvt_ex: valve_ex.vvt
  p_cyl: cyl.p_cyl
  air: cyl.air_inducted

components:
  cyl:
    type: Cylinder
    params: {B: $bore, S: $stroke, l_rod: $rod, CR: $cr, theta_tdc: $theta_tdc,
             C_DE: $C_DE, C_FKG: $C_FKG, C_TFS: $C_TFS, C_TLS: $C_TLS, T_wall: $T_wall,
             medium: $medium, p_start: $p_start, T_start: $T_start, combustion: $combustion,
             theta_EVO: $evo, theta_IVC: $ivo + $iv_duration}
  runner_entry: {type: Orifice, params: {A: 8 cm^2, Cd: 0.9, medium: $medium}}
  runner:
    type: Volume
    params: {V: $runner_volume, p_start: $p_start, T_start: $T_start, Xi_start: [0, 0.05],
             medium: $medium}
  valve_in:
    type: PoppetValve
    params: {D: 26 mm, L_max: 8.5 mm, theta_open: $ivo, duration: $iv_duration,
             theta_tdc: $theta_tdc, medium: $medium}
  valve_ex:
    type: PoppetValve
    params: {D: 22 mm, L_max: 8 mm, theta_open: $evo, duration: $ev_duration,
             theta_tdc: $theta_tdc, medium: $medium}

connections:
  - [runner_entry.port_b, runner.ports.1]
  - [runner.ports.2, valve_in.port_a]
  - [valve_in.port_b, cyl.intake]
  - [cyl.exhaust, valve_ex.port_a]
  - [cyl.flange, valve_in.flange, valve_ex.flange]
