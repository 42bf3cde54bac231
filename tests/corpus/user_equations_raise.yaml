# expect: leaky (RaisingInertia): its equations() raised ZeroDivisionError: division by zero at raising.py:12
# line: 6
library: [lib/raising.py]
components:
  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}
  leaky: {type: RaisingInertia}
connections:
  - [src.flange, leaky.flange]
