"""The Python API: load a netlist, override parameters, compile, simulate, get signals.

    import cdasys
    model = cdasys.load("models/examples/two_inertias.yaml", {"J2.J": "0.5 kg*m^2"})
    result = model.simulate(stop_time="2 s")
    result["J1.w"]                  # numpy array, SI (rad/s)
    result.get("J1.w", "rpm")       # converted
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import networkx as nx

from cdasys.components.base import ComponentError
from cdasys.solver import Compiled, Experiment, Result, Simulator, compile_model
from cdasys.solver.flatten import CompileError

from .build import build_graph, load_library
from .experiment import EXPERIMENT_KEYS, check_experiment, parse_experiment, setting
from .netlist import At, Overrides, did_you_mean, expand, load_document
from .yamlio import NetlistError


class Model:
    """A netlist loaded, expanded and checked: ready to compile and simulate."""

    def __init__(self, path: str | Path, overrides: dict[str, Any] | None = None):
        self.path = Path(path)
        self.doc = load_document(self.path)
        self._overrides = dict(overrides or {})
        self._build()

    # -- loading --------------------------------------------------------------------
    def _build(self) -> None:
        ov = {k: v for k, v in self._overrides.items() if not k.startswith("experiment.")}
        exp_ov = {k[len("experiment."):]: (v.value, v.where) if isinstance(v, At) else
                  (v, "--set") for k, v in self._overrides.items()
                  if k.startswith("experiment.")}
        overrides = Overrides(ov)
        self.expanded = expand(self.doc, overrides)
        for lib, where in self.expanded.libraries:
            load_library(lib, where)
        overrides.check_all_used()
        self.graph, self.components, self.connections = build_graph(self.expanded)
        self.experiment = parse_experiment(self.doc.get("experiment"), exp_ov)
        self.description = str(self.doc.get("description") or "")
        self._compiled: Compiled | None = None

    def set(self, name: str, value: Any) -> Model:
        """Override a parameter ("J1.J", "0.2 kg*m^2") or an experiment setting
        ("experiment.stop_time", "2 s"); the model is rebuilt (the compiled library is
        reused when only values change)."""
        self._overrides[name] = value
        self._build()
        return self

    def where(self, component: str | None) -> str | None:
        """The netlist file:line of a component (for messages)."""
        if component is None:
            return None
        c = component
        while c:
            if c in self.expanded.components:
                return self.expanded.components[c].where
            if "." not in c:
                break
            c = c.rsplit(".", 1)[0]
        return None

    # -- compiling ------------------------------------------------------------------
    def compile(self) -> Compiled:
        if self._compiled is None:
            try:
                self._compiled = compile_model(self.components, self.connections)
            except (CompileError, ComponentError) as exc:
                raise NetlistError(str(exc), self.where(exc.where) or
                                   getattr(exc, "where", None) or str(self.path)) from None
        return self._compiled

    def check(self) -> dict[str, int]:
        """Compile without simulating; the counts of `cdasys check`."""
        return self.compile().counts()

    # -- simulating -----------------------------------------------------------------
    def experiment_with(self, **settings: Any) -> Experiment:
        base = self.experiment
        wheres = dict(getattr(base, "wheres", {}))
        for k, v in settings.items():
            setattr(base, k, setting(k, v, "simulate()"))
            wheres[k] = "simulate()"
        if "cycles" in settings:
            base.domain = base.domain if "domain" in settings else "crank"
            base.stop_angle = None
        base.wheres = wheres  # type: ignore[attr-defined]
        check_experiment(base, str(self.path))
        return base

    def simulator(self, **settings: Any) -> Simulator:
        exp = self.experiment_with(**settings) if settings else self.experiment
        comp = self.compile()
        if exp.domain == "crank":
            if not exp.crank:
                raise NetlistError("experiment.crank must name the crank angle variable "
                                   "(e.g. crank.phi)", str(self.path))
            al = comp.flat.aliases.get(exp.crank)
            if al is not None and al[0] > 0:
                exp.crank = al[1]  # the state that the crank angle is an alias of
            if exp.crank not in comp.dae.x:
                raise NetlistError(f"experiment.crank '{exp.crank}' is not a state of the "
                                   "model", str(self.path),
                                   did_you_mean(exp.crank, set(comp.dae.x)))
            k = comp.dae.x.index(exp.crank)
            if getattr(exp, "cycles", None):
                exp.stop_angle = float(comp.dae.x0[k]) + exp.cycles * 4 * math.pi
        from .report import cylinders, engine_outputs
        if cylinders(self) and exp.outputs != ["*"]:
            exp.outputs = list(dict.fromkeys(exp.outputs + engine_outputs(self)))
        try:
            return Simulator(comp, exp)
        except (ValueError, CompileError) as exc:
            raise NetlistError(str(exc), str(self.path)) from None

    def simulate(self, **settings: Any) -> Result:
        """Run the experiment (settings as in the netlist's experiment:, with units)."""
        sim = self.simulator(**settings)
        res = sim.run()
        res.summary.update(self.run_summary(sim, res))
        return res

    def engine_summary(self, res: Result) -> dict[str, Any]:
        from .report import engine_report
        return engine_report(self, res)

    def run_summary(self, sim: Simulator, res: Result) -> dict[str, Any]:
        comp = self.compile()
        span = float(res.time[-1] - res.time[0]) if len(res.time) > 1 else 0.0
        wall = sim.run_time
        out = {
            "model": str(self.path),
            "description": self.description,
            "counts": comp.counts(),
            "solver": sim.plugin,
            "compiled": sim.exp.compiled,
            "timings": {
                "compile pipeline": {"value": sum(comp.timings.values()), "unit": "s"},
                "build functions": {"value": sim.build_time, "unit": "s"},
                "C compile": {"value": sim.compile_time, "unit": "s",
                              "cached": sim.cached},
                "simulation": {"value": wall, "unit": "s",
                               "of which": {k: round(v, 4) for k, v in
                                            getattr(sim, "split", {}).items()}},
            },
            "simulated time": {"value": span, "unit": "s"},
            "real-time factor": {"value": wall / span if span > 0 else None, "unit": "1",
                                 "note": "wall time / simulated time (< 1: faster than "
                                         "real time)"},
        }
        if getattr(sim, "stopped_by", None):
            out["stopped by"] = sim.stopped_by
        out.update(self.engine_summary(res))
        return out

    def graph_copy(self) -> nx.MultiGraph:
        return self.graph.copy()


def load(path: str | Path, overrides: dict[str, Any] | None = None) -> Model:
    """Load and check a netlist; `overrides` maps parameter names to values with units."""
    return Model(path, overrides)


__all__ = ["EXPERIMENT_KEYS", "Model", "load", "parse_experiment"]
