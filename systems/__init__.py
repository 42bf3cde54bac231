"""Netlist -> model: YAML netlists read with their lines (yamlio, overlay, expand,
expressions, experiment, netlist), the component graph and its checks (build, templates,
values, engine, engine_inject), the model and its Python API (model), runs with their
folders, reports and accounts (run, report, report_plots, accounts, provenance,
graphplot). The studies built on a model are in `cdasys.systems.studies`."""
