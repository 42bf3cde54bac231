# expect: have no reference potential
# line: 4
components:
  bat: {type: Battery}
  R: {type: Resistor, params: {R: 1 ohm}}
connections:
  - [bat.p, R.p]
  - [bat.n, R.n]
