# expect: 'remove' must be a list of component names, not text
# line: 5
# remove: J2 was walked letter by letter ("no component 'J'")
extends: lib/base.yaml
remove: J2
