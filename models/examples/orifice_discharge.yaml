description: >
  A 1 litre tank of air at 5 bar and 300 K discharging adiabatically through a 1 mm^2
  orifice into the atmosphere. Analytic reference: isentropic blowdown (choked, then
  subsonic), see tests/test_fluid.py.

components:
  tank:    {type: Volume, params: {V: 1 l, p_start: 5 bar, T_start: 300 K, medium: air_const}}
  orifice: {type: Orifice, params: {A: 1 mm^2, Cd: 1, medium: air_const}}
  ambient: {type: Ambient, params: {p: 1 bar, T: 300 K, medium: air_const}}

connections:
  - [tank.ports.1, orifice.port_a]
  - [orifice.port_b, ambient.ports.1]

experiment:
  stop_time: 12 s
  output_interval: 10 ms
  rtol: 1e-9
  atol: 1e-10

plots:
  - {title: Tank pressure, y: [tank.p], unit: bar, file: pressure.png}
  - {title: Mass flow, y: [orifice.m_flow], unit: g/s, file: mass_flow.png}
