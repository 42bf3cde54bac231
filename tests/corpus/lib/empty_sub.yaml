description: a subsystem that forgot its components
