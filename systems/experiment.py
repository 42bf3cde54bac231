"""The `experiment:` section: each setting read with its unit and checked at once, so that
`cdasys check` refuses what a run could not do (a stop time that is not a number, an
output interval of zero, a tolerance that is not positive, a cycle count that is not a
whole number), naming the setting and its file:line."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np

from cdasys.components import units as U
from cdasys.components.base import Component, SampledBlock
from cdasys.solver import Compiled, Experiment
from cdasys.solver.simulate import select_outputs

from .overlay import where_of
from .yamlio import NetlistError, clip, did_you_mean

#: setting -> unit kind ("s" a time, "rad" an angle, "1" a plain number, None: not a number)
EXPERIMENT_KEYS = {
    "start_time": "s", "stop_time": "s", "output_interval": "s", "rtol": "1", "atol": "1",
    "solver": None, "compiled": None, "domain": None, "crank": None, "cycles": "1",
    "stop_angle": "rad", "output_angle": "rad", "max_num_steps": "1", "outputs": None,
    "progress": None,
}
CHOICES = {"solver": ("auto", "cvodes", "idas", "cvode_c"), "domain": ("time", "crank")}
#: numeric settings: (lowest allowed, is the lowest allowed itself, highest, whole number)
RANGES: dict[str, tuple[float, bool, float, bool]] = {
    "output_interval": (0.0, False, math.inf, False),
    "output_angle": (0.0, False, math.inf, False),
    "rtol": (0.0, False, 1.0, False),
    "atol": (0.0, False, math.inf, False),
    "cycles": (1.0, True, 1e6, True),
    "max_num_steps": (1.0, True, 1e9, True),
    "stop_angle": (-math.inf, False, math.inf, False),
}
EXAMPLES = {"start_time": "0 s", "stop_time": "1 s", "output_interval": "1 ms",
            "rtol": "1e-6", "atol": "1e-8", "cycles": "10", "max_num_steps": "200000",
            "stop_angle": "7200 deg", "output_angle": "0.5 deg"}


def _text(k: str, v: Any, w: str) -> str:
    if not isinstance(v, str):
        raise NetlistError(f"experiment.{k} must be text, not {clip(v)}", w,
                           f"one of {', '.join(CHOICES[k])}" if k in CHOICES else None)
    if k in CHOICES and v not in CHOICES[k]:
        raise NetlistError(f"experiment.{k} '{clip(v)}' is not {', '.join(CHOICES[k])}", w,
                           did_you_mean(v, set(CHOICES[k])))
    return v


def _flag(k: str, v: Any, w: str) -> bool:
    if isinstance(v, str) and v.lower() in ("true", "false", "yes", "no", "1", "0"):
        v = v.lower() in ("true", "yes", "1")
    if not isinstance(v, bool):
        raise NetlistError(f"experiment.{k} must be true or false, not {clip(v)}", w)
    return v


def _outputs(v: Any, w: str) -> list[str]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
        raise NetlistError("experiment.outputs must be a list of names or patterns", w,
                           "e.g. outputs: [J1.w, 'cyl*.p']")
    return list(v)


def _number(k: str, v: Any, w: str) -> float | int:
    kind = EXPERIMENT_KEYS[k]
    ex = EXAMPLES.get(k, "1")
    try:
        mag, u = U.parse_quantity(v)
    except U.UnitError as exc:
        raise NetlistError(f"experiment.{k}: {exc}", w, f"e.g. {k}: {ex}") from None
    if kind == "s" and not U.same_dimension(u, "s"):
        raise NetlistError(f"experiment.{k} must be a time, not '{clip(v)}'", w,
                           f"e.g. {k}: {ex}")
    if kind == "rad" and not U.is_angle(u):
        raise NetlistError(f"experiment.{k} must be an angle, not '{clip(v)}'", w,
                           f"e.g. {k}: {ex}")
    if kind == "1" and u != "1":
        raise NetlistError(f"experiment.{k} takes a plain number, not '{clip(v)}'", w,
                           f"e.g. {k}: {ex}")
    if np.ndim(mag) != 0:
        raise NetlistError(f"experiment.{k} takes one value, not a list", w)
    val = float(U.to_si(mag, u))
    lo, lo_ok, hi, whole = RANGES.get(k, (-math.inf, False, math.inf, False))
    if val < lo or (val == lo and not lo_ok) or val > hi:
        rel = ">=" if lo_ok else ">"
        rng = f"{rel} {lo:g}" + (f" and <= {hi:g}" if math.isfinite(hi) else "")
        raise NetlistError(f"experiment.{k} must be {rng}, not '{clip(v)}'", w,
                           f"e.g. {k}: {ex}")
    if whole:
        if val != int(val):
            raise NetlistError(f"experiment.{k} must be a whole number, not '{clip(v)}'", w,
                               f"e.g. {k}: {ex}")
        return int(val)
    return val


def setting(k: str, v: Any, w: str) -> Any:
    """One experiment setting's value (SI), checked; NetlistError at `w` if it is bad."""
    if k not in EXPERIMENT_KEYS:
        raise NetlistError(f"unknown experiment setting '{clip(k)}'", w,
                           did_you_mean(k, set(EXPERIMENT_KEYS)) or
                           f"settings: {', '.join(EXPERIMENT_KEYS)}")
    if k in ("solver", "domain", "crank"):
        return _text(k, v, w)
    if k in ("compiled", "progress"):
        return _flag(k, v, w)
    if k == "outputs":
        return _outputs(v, w)
    return _number(k, v, w)


def parse_experiment(doc: Any, overrides: dict[str, tuple[Any, str]]) -> Experiment:
    """The experiment of a netlist (its `experiment:` mapping, then the overrides
    `name -> (value, where)`), every setting and their combination checked."""
    raw: dict[str, tuple[Any, str]] = {}
    if doc is not None:
        if not isinstance(doc, dict):
            raise NetlistError("experiment: must be a mapping", where_of(doc))
        for k, v in doc.items():
            raw[k] = (v, where_of(doc, k))
    raw.update(overrides)
    exp = Experiment()
    for k, (v, w) in raw.items():
        setattr(exp, k, setting(k, v, w))
    exp.wheres = {k: w for k, (_, w) in raw.items()}  # type: ignore[attr-defined]
    if getattr(exp, "cycles", None) is not None:
        exp.domain = exp.domain if "domain" in raw else "crank"
        exp.stop_angle = None  # set when the start angle is known
    check_experiment(exp, where_of(doc) if doc is not None else "experiment")
    return exp


def check_experiment(exp: Experiment, default_where: str) -> None:
    """The settings together: a time span that is one, a crank-domain run that has an
    end and a crank angle. A setting of the other domain is not used: said in
    `exp.notes` (warnings, "file:line: ...")."""
    wheres: dict[str, str] = getattr(exp, "wheres", {})
    notes: list[str] = []
    exp.notes = notes  # type: ignore[attr-defined]

    def at(*keys: str) -> str:
        return next((wheres[k] for k in keys if k in wheres), default_where)

    given = set(wheres)
    if exp.domain == "crank":
        if not exp.crank:
            raise NetlistError("experiment.crank must name the crank angle variable in the "
                               "crank domain", at("domain", "cycles"), "e.g. crank: crank.phi")
        if "cycles" in given and "stop_angle" in given:
            raise NetlistError("experiment: give cycles or stop_angle, not both",
                               at("stop_angle"))
        if getattr(exp, "cycles", None) is None and exp.stop_angle is None:
            raise NetlistError("experiment: a crank-domain run needs cycles or stop_angle",
                               at("domain"), "e.g. cycles: 10")
        for k in ("output_interval", "stop_time"):
            if k in given:
                notes.append(f"{at(k)}: experiment.{k} is not used: it is a time-domain "
                             "setting, and this experiment runs in the crank domain (use "
                             "output_angle, and cycles or stop_angle)")
        cycles = getattr(exp, "cycles", None)
        step = exp.output_angle or math.radians(1.0)
        if cycles is not None and cycles * 4 * math.pi / step > 1e7:
            raise NetlistError(f"experiment: {cycles} cycles every {math.degrees(step):g} "
                               "deg is more than 10 million output points",
                               at("cycles", "output_angle"), "give fewer cycles or a "
                               "larger output_angle")
        return
    for k in ("stop_angle", "output_angle", "cycles"):
        if k in given:
            notes.append(f"{at(k)}: experiment.{k} is not used: it is a crank-domain "
                         "setting, and this experiment runs in the time domain (set "
                         "domain: crank and crank: <crank angle variable>)")
    if exp.stop_time is None or exp.stop_time <= exp.start_time:
        raise NetlistError(f"experiment.stop_time ({exp.stop_time:g} s) must be after "
                           f"start_time ({exp.start_time:g} s)",
                           at("stop_time", "start_time"), "e.g. stop_time: 1 s")
    span = exp.stop_time - exp.start_time
    if exp.output_interval is not None and span / exp.output_interval > 1e7:
        raise NetlistError(f"experiment.output_interval ({exp.output_interval:g} s) gives "
                           f"more than 10 million output points over {span:g} s",
                           at("output_interval"), "give a longer interval")


def _at(exp: Experiment, *keys: str) -> str | None:
    wheres: dict[str, str] = getattr(exp, "wheres", {})
    return next((wheres[k] for k in keys if k in wheres), None)


def experiment_against_components(exp: Experiment, components: dict[str, Component],
                                  place: Callable[[str | None], str]) -> None:
    """What the experiment needs of the components, before any maths: the crank angle a
    variable of a component, sampled blocks and crank events in the right domain."""
    at = _at(exp, "crank", "domain") or place(None)
    if exp.domain == "crank" and exp.crank:
        _crank_names_a_variable(exp.crank, components, at)
    for path, c in components.items():
        if isinstance(c, SampledBlock) and c.clock_domain != exp.domain:
            raise NetlistError(
                f"sampled block {path} has a {c.clock_domain} period but the experiment "
                f"runs in the {exp.domain} domain", place(path),
                "set experiment.domain: crank and experiment.crank" if
                exp.domain == "time" else "give its period in crank degrees")
        if exp.domain != "crank" and c.crank_events():
            raise NetlistError(f"{path} has crank-angle events: run it in the crank domain",
                               place(path), "set experiment.domain: crank and "
                               "experiment.crank")


def _crank_names_a_variable(name: str, components: dict[str, Component], at: str) -> None:
    """`component.variable` or `component.port.field` (the component being the longest
    prefix of the name that is one)."""
    parts = name.split(".")
    heads = [".".join(parts[:i]) for i in range(len(parts) - 1, 0, -1)]
    comp = next((h for h in heads if h in components), None)
    hint = "name the angle of the crank's inertia, e.g. crank.phi"
    if comp is None:
        raise NetlistError(f"experiment.crank '{clip(name)}': no component "
                           f"'{clip(heads[-1] if heads else name)}'", at,
                           did_you_mean(heads[-1] if heads else name, set(components))
                           or hint)
    c = components[comp]
    rest = name[len(comp) + 1:]
    fields = {f"{p}.{f}" for p, d in c.port_decls().items()
              for f in getattr(getattr(d, "connector", None), "fields", {})}
    port_rest = re.sub(r"\[\d+\]", "", rest)
    if rest not in c.var_decls() and port_rest not in fields:
        raise NetlistError(f"experiment.crank '{clip(name)}': {comp} has no variable "
                           f"'{clip(rest)}'", at,
                           did_you_mean(rest, set(c.var_decls()) | fields) or hint)


def experiment_against_compiled(exp: Experiment, comp: Compiled,
                                place: Callable[[str | None], str]) -> list[str]:
    """What the experiment needs of the compiled model: the crank angle a state (its
    stop angle after its start), the solver able to take the model; warnings for
    outputs that match nothing. Sets the stop angle of a run given in cycles."""
    at = _at(exp, "crank", "domain") or place(None)
    if exp.domain == "crank":
        al = comp.flat.aliases.get(exp.crank or "")
        if al is not None and al[0] > 0:
            exp.crank = al[1]  # the state that the crank angle is an alias of
        if exp.crank not in comp.dae.x:
            raise NetlistError(f"experiment.crank '{exp.crank}' is not a state of the "
                               "model", at, did_you_mean(exp.crank, set(comp.dae.x)) or
                               "name the angle of the crank's inertia, e.g. crank.phi")
        unit = comp.dae.units.get(exp.crank, "1")
        if not U.is_angle(unit):
            raise NetlistError(f"experiment.crank '{exp.crank}' is in {U.pretty(unit)}, not "
                               "an angle", at, "name the angle of the crank's inertia, e.g. "
                               "crank.phi")
        k = comp.dae.x.index(exp.crank)
        if getattr(exp, "cycles", None):
            exp.stop_angle = float(comp.dae.x0[k]) + exp.cycles * 4 * math.pi
        elif exp.stop_angle is not None and exp.stop_angle <= comp.dae.x0[k]:
            raise NetlistError(f"experiment.stop_angle ({math.degrees(exp.stop_angle):g} "
                               f"deg) is not after the start angle of {exp.crank} "
                               f"({math.degrees(comp.dae.x0[k]):g} deg)",
                               _at(exp, "stop_angle") or at)
    if exp.solver in ("cvodes", "cvode_c") and not comp.dae.is_ode:
        raise NetlistError(f"experiment.solver {exp.solver} cannot take the algebraic loop "
                           f"variables {', '.join(comp.dae.z[:4])}",
                           _at(exp, "solver") or at, "use solver: idas or auto")
    unmatched = [pat for pat in exp.outputs if pat != "*" and
                 not select_outputs(comp.dae.names, [pat])]
    if not unmatched:
        return []
    head = unmatched[0].split(".")[0] + "."
    same = {n for n in comp.dae.names if n.startswith(head)}
    hint = did_you_mean(unmatched[0], same) if same else None
    verb = "matches" if len(unmatched) == 1 else "match"
    return [f"{_at(exp, 'outputs') or at}: experiment.outputs: "
            f"{', '.join(repr(p) for p in unmatched[:4])} {verb} no variable of the model"
            + (f" ({hint})" if hint else "")]
