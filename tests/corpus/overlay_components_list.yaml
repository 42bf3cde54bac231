# expect: 'components' must be a mapping of name: {type, params}, not a list
# line: 4
extends: lib/base.yaml
components: [J1, J2]
