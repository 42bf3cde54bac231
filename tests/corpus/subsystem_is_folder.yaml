# expect: subsystem Seg: lib/folder_sub.yaml is a folder, not a netlist file
# line: 3
subsystems: {Seg: lib/folder_sub.yaml}
components:
  s: {type: Seg}
