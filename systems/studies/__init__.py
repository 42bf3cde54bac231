"""Studies built on a model (the layer above `cdasys.systems`, which turns a netlist into
a model and runs it): the MHSG study of `cdasys run` (study*.py), the sensitivity study
(sensitivity*.py), operating-point sweeps (sweep*.py), the calibration of the flame
multipliers against measured pressure (calibrate.py, closed_cycle.py, pressure_data.py,
synth.py), the mode-switch indices (transition.py), the HIL class's pressure traces
(hil_traces.py) and the local and Dask workers they run on (parallel.py). Nothing in
`cdasys.systems` imports from here."""
