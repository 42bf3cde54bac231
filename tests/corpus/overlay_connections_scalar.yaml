# expect: 'connections' must be a list of connections, not text
# line: 4
extends: lib/base.yaml
connections: J1.flange_b
