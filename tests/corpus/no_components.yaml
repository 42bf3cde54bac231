# expect: the netlist has no components
# line: 3
components: {}
connections: []
