# expect: of s has no components
# line: 1
# file: lib/empty_sub.yaml
# the error is in the subsystem file, lib/empty_sub.yaml line 1
subsystems: {Empty: lib/empty_sub.yaml}
components:
  s: {type: Empty}
  J1: {type: Inertia, params: {J: 1 kg*m^2}}
