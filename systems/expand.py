"""Expansion of a netlist document: subsystems replaced by their components (names
prefixed with the instance name, `$parameter` references and expressions evaluated,
exposed ports mapped), and command-line overrides applied.

Everything written for a subsystem instance must land somewhere: a binding `mass.J` or
a start `mass.w` names an inner component (a misspelt one is an error with a "did you
mean"), a start is always `component.variable`, the subsystem file holds components, and
an exposed port is checked against its component's ports when the types are known
(`systems.build`). The number of components a netlist expands to is bounded
(`MAX_COMPONENTS`): subsystems of subsystems cannot multiply without end.
"""

from __future__ import annotations

import graphlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from .expressions import REF, evaluate, valued
from .overlay import item_where, load_document, normal_ref, where_of
from .yamlio import LDict, NetlistError, clip, did_you_mean, path_kind

COMPONENT_KEYS = {"type", "params", "start", "description"}
PARAMETER_KEYS = {"default", "description"}
MAX_COMPONENTS = 2000
_NAME = re.compile(r"[A-Za-z_]\w*")
_DOTTED = re.compile(r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*")


@dataclass
class ComponentSpec:
    path: str
    type: str
    params: dict[str, tuple[Any, str]] = field(default_factory=dict)
    start: dict[str, tuple[Any, str]] = field(default_factory=dict)
    where: str = "?"
    description: str = ""


@dataclass
class ConnectionSpec:
    ports: list[str]
    where: str


@dataclass
class Expanded:
    components: dict[str, ComponentSpec]
    connections: list[ConnectionSpec]
    ports: dict[str, str]            # exposed port name -> full inner ref
    parameters: dict[str, tuple[Any, str]]
    libraries: list[tuple[Path, str]] = field(default_factory=list)
    instances: dict[str, str] = field(default_factory=dict)  # subsystem path -> file
    #: every exposed port of every subsystem instance: (full inner ref, where declared)
    exposed: list[tuple[str, str]] = field(default_factory=list)
    #: the engine data of the top-level netlist (systems/engine.py), or None
    engine: Any = None


class At(NamedTuple):
    """An override value with the place it was written (file:line), for messages."""

    value: Any
    where: str


class Overrides:
    """Parameter values set from outside (command line, Python API, a sweep's grid), by
    full name; a value given as `At(value, "file:line")` is reported at that place."""

    def __init__(self, values: dict[str, Any] | None = None, where: str | None = None):
        self.values: dict[str, tuple[Any, str]] = {
            k: (v.value, v.where) if isinstance(v, At) else (v, where or f"override {k}")
            for k, v in (values or {}).items()}
        self.used: set[str] = set()
        self.known: set[str] = set()

    def take(self, name: str) -> tuple[Any, str] | None:
        self.known.add(name)
        if name in self.values:
            self.used.add(name)
            return self.values[name]
        return None

    def matching(self, path: str) -> list[str]:
        """Parameter names set for the component `path` (path.name, name without dots)."""
        pre = path + "."
        return [k[len(pre):] for k in self.values
                if k.startswith(pre) and "." not in k[len(pre):]]

    def check_all_used(self) -> None:
        for k, (v, w) in self.values.items():
            if k not in self.used and not k.startswith("experiment."):
                raise NetlistError(f"{clip(k)}={clip(v)}: no such parameter", w,
                                   did_you_mean(k, self.known) or
                                   "write component.parameter, e.g. J1.J=0.2 kg*m^2")


class _Budget:
    """Shared by one expansion: components made so far, documents read."""

    def __init__(self) -> None:
        self.count = 0
        self.docs: dict[str, LDict] = {}

    def add(self, where: str) -> None:
        self.count += 1
        if self.count > MAX_COMPONENTS:
            raise NetlistError(f"the netlist expands to more than {MAX_COMPONENTS} "
                               "components", where, "subsystems of subsystems multiply: "
                               "use fewer instances")

    def document(self, path: Path) -> LDict:
        key = str(path.resolve())
        if key not in self.docs:
            self.docs[key] = load_document(path)
        return self.docs[key]


def _parameters(doc: LDict) -> dict[str, tuple[Any, str]]:
    params = doc.get("parameters") or {}
    env: dict[str, tuple[Any, str]] = {}
    for n, v in params.items():
        w = where_of(params, n)
        if not isinstance(n, str) or not _NAME.fullmatch(n):
            raise NetlistError(f"parameter name '{clip(n)}' must be a plain identifier "
                               "(letters, digits, _)", w)
        if isinstance(v, dict):
            for k in v:
                if k not in PARAMETER_KEYS:
                    raise NetlistError(f"parameter {n}: unknown key '{clip(k)}'",
                                       where_of(v, k), did_you_mean(k, PARAMETER_KEYS) or
                                       "use default: and description:")
            if v.get("default") is None:
                raise NetlistError(f"parameter {n} has no default:", w,
                                   "e.g. {default: 2 kg, description: mass}")
            v = v.get("default")
        env[n] = (v, w)
    return env


def _environment(doc: LDict, overrides: Overrides, prefix: str,
                 bindings: dict[str, tuple[Any, str]]) -> dict[str, tuple[Any, str]]:
    """The parameters of this (sub)system: declared, bound from above, overridden,
    then evaluated in order (a parameter may use earlier ones)."""
    env = _parameters(doc)
    for n, (v, w) in list(bindings.items()):
        if "." in n:
            continue
        if n not in env:
            raise NetlistError(f"'{clip(n)}' is not a parameter of the subsystem "
                               f"{prefix.rstrip('.') or doc.file}", w,
                               did_you_mean(n, set(env)) or
                               (f"its parameters: {', '.join(sorted(env))}" if env else
                                "it declares no parameters:"))
        env[n] = (v, w)
    for n in list(env):
        o = overrides.take(prefix + n)
        if o is not None:
            env[n] = o
    deps: dict[str, set[str]] = {}
    for n, (v, w) in env.items():
        refs = {m.group(1) or m.group(2) for m in REF.finditer(v)} if isinstance(v, str) \
            else set()
        if n in refs:
            raise NetlistError(f"parameter {n} refers to itself: '{clip(v)}'", w)
        deps[n] = refs & set(env)
    try:
        order = list(graphlib.TopologicalSorter(deps).static_order())
    except graphlib.CycleError as exc:
        cycle = exc.args[1]
        raise NetlistError(f"parameters {' -> '.join(cycle)} refer to each other in a "
                           "circle", env[cycle[0]][1], "give one of them a value") from None
    for n in order:
        v, w = env[n]
        env[n] = (evaluate(v, {k: env[k] for k in env if k != n}, w), w)
    return env


def _check_bound_names(kind: str, values: dict[str, tuple[Any, str]], inner: set[str],
                       instance: str) -> None:
    """Dotted bindings and starts of an instance must name its inner components."""
    for k, (_, w) in values.items():
        if kind == "start" and "." not in k:
            raise NetlistError(f"start: {clip(k)} on the subsystem instance {instance}: "
                               "name the inner component", w,
                               f"write start: {{component.{clip(k)}: ...}}, components: "
                               f"{', '.join(sorted(inner)[:8])}")
        if "." not in k:
            continue
        head = k.split(".", 1)[0]
        if head not in inner:
            raise NetlistError(f"'{clip(k)}': the subsystem instance {instance} has no "
                               f"component '{clip(head)}'", w,
                               did_you_mean(head, inner) or
                               f"its components: {', '.join(sorted(inner)[:8])}")


def expand(doc: LDict, overrides: Overrides | None = None, prefix: str = "",
           bindings: dict[str, tuple[Any, str]] | None = None,
           start_bindings: dict[str, tuple[Any, str]] | None = None,
           _stack: tuple[str, ...] = (), _budget: _Budget | None = None) -> Expanded:
    """Replace subsystems by their components, resolve $parameters and ports."""
    overrides = overrides or Overrides()
    budget = _budget or _Budget()
    eng = None
    if not prefix:
        from .engine import apply_engine  # engine data and the cylinder templates
        eng = apply_engine(doc, overrides)
    bindings = dict(bindings or {})
    start_bindings = dict(start_bindings or {})
    here = Path(getattr(doc, "dir", "."))
    env = _environment(doc, overrides, prefix, bindings)
    comps = doc.get("components") or {}
    instance = prefix.rstrip(".")
    if instance:
        if not comps:
            raise NetlistError(f"the subsystem file {doc.file} of {instance} has no "
                               "components", f"{doc.file}:{doc.line}",
                               "add components: to it")
        _check_bound_names("param", bindings, set(comps), instance)
        _check_bound_names("start", start_bindings, set(comps), instance)
    out = Expanded({}, [], {}, env, _libraries(doc, here), engine=eng)
    inner: dict[str, Expanded] = {}
    for name, spec in comps.items():
        _one_component(doc, name, spec, env, bindings, start_bindings, overrides, prefix,
                       out, inner, here, _stack, budget)
    for j, c in enumerate(doc.get("connections") or []):
        w = item_where(doc["connections"], j)
        out.connections.append(ConnectionSpec(
            [_resolve(r, w, inner, comps, prefix) for r in c], w))
    ports = doc.get("ports") or {}
    for n, ref in ports.items():
        full = _resolve(ref, where_of(ports, n), inner, comps, prefix)
        out.ports[n] = full
        out.exposed.append((full, where_of(ports, n)))
    return out


def _libraries(doc: LDict, here: Path) -> list[tuple[Path, str]]:
    libs: list[tuple[Path, str]] = []
    for j, lib in enumerate(doc.get("library") or []):
        w = item_where(doc["library"], j)
        f = w.rsplit(":", 1)[0]
        libs.append(((Path(f).parent if f not in ("?", "") else here) / str(lib), w))
    return libs


def _check_spec(name: Any, spec: Any, w: str) -> None:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise NetlistError(f"component name '{clip(name)}' must be a plain identifier "
                           "(letters, digits, _)", w)
    if not isinstance(spec, dict):
        raise NetlistError(f"component '{name}' must be a mapping with type: and params:", w,
                           f"e.g. {name}: {{type: Inertia, params: {{J: 1 kg*m^2}}}}")
    for k in spec:
        if k not in COMPONENT_KEYS:
            raise NetlistError(f"component '{name}': unknown key '{clip(k)}'",
                               where_of(spec, k), did_you_mean(k, COMPONENT_KEYS) or
                               "use type:, params:, start:")
    if not isinstance(spec.get("type"), str):
        raise NetlistError(f"component '{name}' has no type:", w,
                           "e.g. type: Inertia (`cdasys components` lists the types)")
    for k in ("params", "start"):
        v = spec.get(k)
        if v is not None and not isinstance(v, dict):
            raise NetlistError(f"component '{name}': {k}: must be a mapping of name: value",
                               where_of(spec, k))
        for key in v or {}:
            if not isinstance(key, str) or not _DOTTED.fullmatch(key):
                raise NetlistError(f"component '{name}': '{clip(key)}' under {k}: is not a "
                                   "name", where_of(v, key),
                                   "write name: value, e.g. J: 1 kg*m^2")


def _one_component(doc: LDict, name: str, spec: Any, env: dict[str, tuple[Any, str]],
                   bindings: dict[str, tuple[Any, str]],
                   start_bindings: dict[str, tuple[Any, str]], overrides: Overrides,
                   prefix: str, out: Expanded, inner: dict[str, Expanded], here: Path,
                   stack: tuple[str, ...], budget: _Budget) -> None:
    comps = doc["components"]
    w = where_of(comps, name)
    _check_spec(name, spec, w)
    tname = spec["type"]
    pvals = spec.get("params") or {}
    svals = spec.get("start") or {}
    path = prefix + name
    p_here = {k: valued(v, env, where_of(pvals, k)) for k, v in pvals.items()}
    s_here = {k: valued(v, env, where_of(svals, k)) for k, v in svals.items()}
    # values given from above for this component (dotted bindings)
    for k, v in bindings.items():
        if k.startswith(name + "."):
            p_here[k[len(name) + 1:]] = v
    for k, v in start_bindings.items():
        if k.startswith(name + "."):
            s_here[k[len(name) + 1:]] = v
    subsystems = doc.get("subsystems") or {}
    if tname in subsystems:
        sub_file = _subsystem_file(subsystems, tname, here)
        key = str(sub_file.resolve())
        if key in stack:
            raise NetlistError(f"subsystem {tname} contains itself", w)
        sub = expand(budget.document(sub_file), overrides, path + ".", p_here, s_here,
                     stack + (key,), budget)
        inner[name] = sub
        out.components.update(sub.components)
        out.connections += sub.connections
        out.libraries += sub.libraries
        out.exposed += sub.exposed
        out.instances[path] = str(sub_file)
        out.instances.update(sub.instances)
        return
    budget.add(w)
    cs = ComponentSpec(path, tname, {}, {}, w, str(spec.get("description") or ""))
    cs.type_where = where_of(spec, "type")  # type: ignore[attr-defined]
    for k, v in p_here.items():
        if "." in k:
            raise NetlistError(f"'{clip(k)}': {name} is a component, not a subsystem", v[1])
        o = overrides.take(f"{path}.{k}")
        cs.params[k] = o if o is not None else v
    # overrides of parameters the netlist leaves at their defaults
    for k in overrides.matching(path):
        if k not in cs.params:
            cs.params[k] = overrides.take(f"{path}.{k}")  # type: ignore[assignment]
    for k, v in s_here.items():
        if "." in k:
            raise NetlistError(f"start '{clip(k)}': {name} is a component, not a "
                               "subsystem", v[1], "name one of its variables")
    cs.start = s_here
    out.components[path] = cs


def _subsystem_file(subsystems: LDict, tname: str, here: Path) -> Path:
    """The file of a subsystem type, relative to the file that declares it."""
    w = where_of(subsystems, tname)
    decl_file = w.rsplit(":", 1)[0]
    decl_dir = Path(decl_file).parent if decl_file not in ("?", "") else here
    sub_file = decl_dir / str(subsystems[tname])
    kind = path_kind(sub_file)
    if kind in ("missing", "bad"):
        raise NetlistError(f"subsystem {tname}: no such file {clip(subsystems[tname])}", w,
                           "the path is relative to the file that declares it")
    if kind == "dir":
        raise NetlistError(f"subsystem {tname}: {clip(subsystems[tname])} is a folder, "
                           "not a netlist file", w)
    return sub_file


def _resolve(ref: Any, where: str, inner: dict[str, Expanded], comps: dict[str, Any],
             prefix: str) -> str:
    """A port reference of this (sub)system as a full inner reference."""
    # an element of a port array may be written ports.2 (plain YAML) or ports[2]
    if not isinstance(ref, str) or "." not in normal_ref(ref):
        raise NetlistError(f"'{clip(ref)}' is not a port reference (write component.port)",
                           where)
    ref = normal_ref(ref)
    head, rest = ref.split(".", 1)
    if head in inner:
        sub = inner[head]
        if rest in sub.ports:
            return sub.ports[rest]
        cand = f"{prefix}{head}.{rest}"
        comp_part = cand.rsplit(".", 1)[0]
        if comp_part in sub.components:
            return cand
        raise NetlistError(f"subsystem instance '{head}' has no port '{clip(rest)}'", where,
                           did_you_mean(rest, set(sub.ports)) or
                           (f"its ports: {', '.join(sorted(sub.ports))}" if sub.ports
                            else "it exposes no ports: (add a ports: section)"))
    if head not in comps:
        raise NetlistError(f"'{clip(ref)}': no component '{clip(head)}'", where,
                           did_you_mean(head, set(comps)))
    return prefix + ref
