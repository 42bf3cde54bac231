# expect: 'disconnect' must be a list of connections of the base, not a number
# line: 4
extends: lib/base.yaml
disconnect: 3
