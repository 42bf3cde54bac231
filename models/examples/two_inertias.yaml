description: >
  Two inertias joined by a spring-damper, driven by a torque step on the first.
  Analytic: relative motion is a damped oscillator with omega_n = sqrt(c (J1+J2)/(J1 J2)),
  zeta = d/2 * sqrt((J1+J2)/(c J1 J2)).

components:
  step:   {type: Step, params: {height: 10 N*m, start_time: 0.1 s}}
  torque: {type: Torque}
  J1:     {type: Inertia, params: {J: 0.15 kg*m^2}}
  spring: {type: SpringDamper, params: {c: 1000 N*m/rad, d: 0.5 N*m*s/rad}}
  J2:     {type: Inertia, params: {J: 0.3 kg*m^2}}

connections:
  - [step.y, torque.tau]
  - [torque.flange, J1.flange_a]
  - [J1.flange_b, spring.flange_a]
  - [spring.flange_b, J2.flange_a]

experiment:
  stop_time: 2 s
  output_interval: 1 ms
  rtol: 1e-9
  atol: 1e-11

plots:
  - {title: Speeds, y: [J1.w, J2.w], unit: rpm, file: speeds.png}
  - {title: Spring torque, y: [spring.tau], file: spring_torque.png}
