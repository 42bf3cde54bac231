# exit: 0
# the base writes tank.ports.1, the overlay tank.ports[1]: one port (docs/netlist.md)
extends: lib/base.yaml
disconnect:
  - ['tank.ports[1]', o.port_a]
connections:
  - [o.port_a, 'tank.ports[1]']
