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

from cdasys.components import units as U
from cdasys.components.base import ComponentError
from cdasys.solver import Compiled, Experiment, Result, Simulator, compile_model
from cdasys.solver.flatten import CompileError

from .build import build_graph, load_library
from .netlist import At, Overrides, did_you_mean, expand, load_document
from .yamlio import LDict, NetlistError

EXPERIMENT_KEYS = {
    "start_time": "s", "stop_time": "s", "output_interval": "s", "rtol": "1", "atol": "1",
    "solver": None, "compiled": None, "domain": None, "crank": None, "cycles": "1",
    "stop_angle": "rad", "output_angle": "rad", "max_num_steps": "1", "outputs": None,
    "progress": None,
}


def parse_experiment(doc: Any, overrides: dict[str, tuple[Any, str]]) -> Experiment:
    raw: dict[str, tuple[Any, str]] = {}
    if doc is not None:
        if not isinstance(doc, dict):
            raise NetlistError("experiment: must be a mapping", None)
        for k, v in doc.items():
            w = doc.where(k) if isinstance(doc, LDict) else "?"
            files = getattr(doc, "files", {})
            if k in files:
                w = f"{files[k]}:{doc.lines.get(k, 0)}"
            raw[k] = (v, w)
    for k, v in overrides.items():
        raw[k] = v
    exp = Experiment()
    for k, (v, w) in raw.items():
        if k not in EXPERIMENT_KEYS:
            raise NetlistError(f"unknown experiment setting '{k}'", w,
                               did_you_mean(k, set(EXPERIMENT_KEYS)) or
                               f"settings: {', '.join(EXPERIMENT_KEYS)}")
        unit = EXPERIMENT_KEYS[k]
        if k in ("solver", "domain", "crank"):
            if not isinstance(v, str):
                raise NetlistError(f"experiment.{k} must be text", w)
            if k == "solver" and v not in ("auto", "cvodes", "idas"):
                raise NetlistError(f"experiment.solver '{v}' is not auto, cvodes or idas", w)
            if k == "domain" and v not in ("time", "crank"):
                raise NetlistError(f"experiment.domain '{v}' is not time or crank", w)
            setattr(exp, k, v)
        elif k in ("compiled", "progress"):
            if isinstance(v, str) and v.lower() in ("true", "false", "yes", "no", "1", "0"):
                v = v.lower() in ("true", "yes", "1")
            if not isinstance(v, bool):
                raise NetlistError(f"experiment.{k} must be true or false", w)
            setattr(exp, k, v)
        elif k == "outputs":
            if isinstance(v, str):
                v = [v]
            if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
                raise NetlistError("experiment.outputs must be a list of names or patterns",
                                   w)
            exp.outputs = list(v)
        else:
            try:
                mag, u = U.parse_quantity(v)
            except U.UnitError as exc:
                raise NetlistError(f"experiment.{k}: {exc}", w) from None
            if unit == "s" and not U.same_dimension(u, "s"):
                raise NetlistError(f"experiment.{k} must be a time, e.g. '1 s', not '{v}'", w)
            if unit == "rad" and not U.is_angle(u):
                raise NetlistError(f"experiment.{k} must be an angle, e.g. '720 deg', "
                                   f"not '{v}'", w)
            if unit == "1" and u != "1":
                raise NetlistError(f"experiment.{k} takes a plain number, not '{v}'", w)
            val = U.to_si(mag, u)
            if k in ("cycles", "max_num_steps"):
                val = int(val)
            setattr(exp, k, val)
    if getattr(exp, "cycles", None) is not None:
        exp.domain = exp.domain if "domain" in raw else "crank"
        exp.stop_angle = None  # set when the start angle is known
    return exp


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
            import logging
            import time
            t0 = time.perf_counter()
            try:
                self._compiled = compile_model(self.components, self.connections)
                logging.getLogger("cdasys").info(
                    "pipeline: %d components -> %d equations, %d states (%.1f s)",
                    len(self.components), self._compiled.counts().get("equations", 0),
                    len(self._compiled.dae.x), time.perf_counter() - t0)
            except (CompileError, ComponentError) as exc:
                raise NetlistError(str(exc), self.where(exc.where) or
                                   getattr(exc, "where", None) or str(self.path)) from None
        return self._compiled

    def check(self) -> dict[str, int]:
        """Compile without simulating; the counts of `cdasys check`."""
        return self.compile().counts()

    # -- simulating -----------------------------------------------------------------
    def experiment_with(self, **settings: Any) -> Experiment:
        exp = parse_experiment(None, {k: (v, "simulate()") for k, v in settings.items()})
        base = self.experiment
        for k in settings:
            setattr(base, k, getattr(exp, k))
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
        out: dict[str, Any] = {
            "model": str(self.path),
            "netlist_description": self.description,
            "counts": comp.counts(),
            "solver": sim.plugin,
            "compiled": sim.exp.compiled,
            "domain": sim.exp.domain,
            "timings": {
                "compile_pipeline": {"value": sum(comp.timings.values()), "unit": "s"},
                "build_functions": {"value": sim.build_time, "unit": "s"},
                "C_compile": {"value": sim.compile_time, "unit": "s",
                              "cached": sim.cached},
                "simulation": {"value": wall, "unit": "s",
                               "of_which": {k.replace(" ", "_"): round(v, 4) for k, v in
                                            getattr(sim, "split", {}).items()}},
            },
            "simulated_time": {"value": span, "unit": "s"},
            "real_time_factor": {"value": wall / span if span > 0 else None, "unit": "1",
                                 "note": "wall time / simulated time (< 1: faster than "
                                         "real time)"},
        }
        if self._overrides:
            out["netlist_description_note"] = (
                "the netlist's own text, before the overrides (provenance.overrides); "
                "what ran is in engine.mode and operating_point")
        if getattr(sim, "stopped_by", None):
            out["stopped_by"] = sim.stopped_by
        out.update(self.engine_summary(res))
        return out

    def graph_copy(self) -> nx.MultiGraph:
        return self.graph.copy()


def load(path: str | Path, overrides: dict[str, Any] | None = None) -> Model:
    """Load and check a netlist; `overrides` maps parameter names to values with units."""
    return Model(path, overrides)
