"""Netlists: YAML files of components and connections, subsystems and overlays.

A netlist is read in three steps, each with line numbers for its messages:

1. `load_document`: the file, merged onto the files it `extends:` (overlays);
2. `expand`: subsystems replaced by their components (names prefixed with the instance
   name, `$parameter` references and expressions evaluated, exposed ports mapped), and
   command-line overrides applied;
3. `systems.build`: types resolved, parameter values converted to SI with their
   dimensions checked, the graph checked, and Component objects made.

The format is documented in docs/netlist.md.
"""

from __future__ import annotations

import ast
import difflib
import operator
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import pint

from cdasys.components import units as U

from .yamlio import LDict, LList, NetlistError, load_yaml

TOP_KEYS = {"description", "extends", "library", "subsystems", "parameters", "ports",
            "components", "remove", "connections", "disconnect", "experiment", "outputs",
            "plots", "summary", "report", "study"}
COMPONENT_KEYS = {"type", "params", "start", "description"}


def did_you_mean(name: str, options: list[str] | set[str]) -> str | None:
    m = difflib.get_close_matches(str(name), sorted(options), n=1, cutoff=0.6)
    return f"did you mean '{m[0]}'?" if m else None


def load_sections(path: str | Path, keys: set[str], shape: str,
                  section: str = "section") -> LDict:
    """A YAML file that is a mapping of known sections (sweep files, synth specs):
    `shape` says what it should be when it is not a mapping; an unknown section is an
    error at its line with a "did you mean"."""
    doc = load_yaml(Path(path), str(path))
    if not isinstance(doc, LDict):
        raise NetlistError(shape, f"{path}:1")
    for k in doc:
        if k not in keys:
            raise NetlistError(f"unknown {section} '{k}'", doc.where(k),
                               did_you_mean(k, keys) or
                               f"sections: {', '.join(sorted(keys))}")
    return doc


# ----------------------------------------------------------------------- documents


def _ldict(file: str = "?", line: int = 0) -> LDict:
    d = LDict()
    d.file, d.line, d.lines = file, line, {}
    d.files = {}  # type: ignore[attr-defined]
    return d


def _where(d: Any, key: Any = None) -> str:
    if isinstance(d, LDict):
        files = getattr(d, "files", {})
        f = files.get(key, d.file) if key is not None else d.file
        ln = d.lines.get(key, d.line) if key is not None else d.line
        return f"{f}:{ln}"
    if isinstance(d, LList):
        return d.where(key)
    return "?"


def _merge(base: Any, over: Any, deep: set[str] | None = None) -> Any:
    """Entries of `over` replace those of `base`; keys in `deep` merge recursively."""
    if not isinstance(base, dict) or not isinstance(over, dict):
        return over
    out = _ldict(getattr(base, "file", "?"), getattr(base, "line", 0))
    for src in (base, over):
        for k, v in src.items():
            if deep and k in deep and k in out and isinstance(out[k], dict) and \
                    isinstance(v, dict):
                out[k] = _merge(out[k], v)
            else:
                out[k] = v
            out.lines[k] = src.lines.get(k, src.line) if isinstance(src, LDict) else 0
            out.files[k] = (getattr(src, "files", {}).get(k, getattr(src, "file", "?")))
    return out


def _same_conn(a: list[str], b: list[str]) -> bool:
    return sorted(map(str, a)) == sorted(map(str, b))


def load_document(path: str | Path, _stack: tuple[str, ...] = ()) -> LDict:
    """A netlist file merged onto the files it extends (relative to its own folder)."""
    p = Path(path)
    key = str(p.resolve()) if p.exists() else str(p)
    if key in _stack:
        raise NetlistError(f"{p} extends itself (through {' -> '.join(_stack)})")
    doc = load_yaml(p, str(path))
    if not isinstance(doc, LDict):
        raise NetlistError("a netlist must be a mapping with components: and connections:",
                           f"{path}:1")
    for k in doc:
        if k not in TOP_KEYS:
            raise NetlistError(f"unknown section '{k}'", _where(doc, k),
                               did_you_mean(k, TOP_KEYS) or
                               f"sections: {', '.join(sorted(TOP_KEYS))}")
    base_names = doc.get("extends")
    if base_names is None:
        for sec in ("components", "parameters", "subsystems", "experiment", "ports"):
            if sec in doc and doc[sec] is not None and not isinstance(doc[sec], dict):
                raise NetlistError(f"'{sec}' must be a mapping", _where(doc, sec))
        doc.dir = p.parent  # type: ignore[attr-defined]
        return doc
    bases = base_names if isinstance(base_names, list) else [base_names]
    merged: LDict | None = None
    for b in bases:
        if not isinstance(b, str):
            raise NetlistError("extends: takes a file name or a list of them",
                               _where(doc, "extends"))
        bp = (p.parent / b)
        if not bp.exists():
            raise NetlistError(f"extends a file that does not exist: {b}",
                               _where(doc, "extends"))
        bd = load_document(bp, _stack + (key,))
        merged = bd if merged is None else _apply_overlay(merged, bd)
    assert merged is not None
    out = _apply_overlay(merged, doc)
    out.dir = p.parent  # type: ignore[attr-defined]
    out.base_dir = getattr(merged, "dir", p.parent)  # type: ignore[attr-defined]
    return out


def _apply_overlay(base: LDict, over: LDict) -> LDict:
    out = _merge(base, _ldict())  # a copy that keeps the lines of the base
    out.dir = getattr(base, "dir", Path("."))  # type: ignore[attr-defined]
    for k, v in over.items():
        if k == "extends":
            continue
        w = _where(over, k)
        if k == "components":
            comps = _ldict(*(_file_line(base.get("components"))))
            for name, spec in (base.get("components") or {}).items():
                comps[name] = spec
                comps.lines[name] = base["components"].lines.get(name, 0)
                comps.files[name] = _where(base["components"], name).rsplit(":", 1)[0]
            for name, spec in (v or {}).items():
                if name in comps and isinstance(comps[name], dict) and isinstance(spec, dict):
                    comps[name] = _merge(comps[name], spec, {"params", "start"})
                else:
                    comps[name] = spec
                comps.lines[name] = v.lines.get(name, 0)
                comps.files[name] = v.file
            out["components"] = comps
        elif k == "remove":
            comps = out.get("components") or _ldict()
            for i, name in enumerate(v or []):
                if name not in comps:
                    raise NetlistError(f"remove: no component '{name}' in the base netlist",
                                       _where(v, i), did_you_mean(name, set(comps)))
                del comps[name]
                conns = out.get("connections") or []
                keep = _llist_like(conns)
                for j, c in enumerate(conns):
                    if not any(str(r).split(".")[0] == name for r in c):
                        _append(keep, c, conns, j)
                out["connections"] = keep
        elif k == "connections":
            base_c = out.get("connections") or []
            conns = _llist_like(base_c)
            for j, c in enumerate(base_c):
                _append(conns, c, base_c, j)
            for j, c in enumerate(v or []):
                _append(conns, c, v, j)
            out["connections"] = conns
        elif k == "disconnect":
            conns = out.get("connections") or []
            keep = _llist_like(conns)
            used = [False] * len(v or [])
            for j, c in enumerate(conns):
                hit = next((i for i, d in enumerate(v or []) if isinstance(d, list)
                            and _same_conn(d, c)), None)
                if hit is None:
                    _append(keep, c, conns, j)
                else:
                    used[hit] = True
            for i, u in enumerate(used):
                if not u:
                    raise NetlistError(f"disconnect: the base netlist has no connection "
                                       f"{list(v[i])}", _where(v, i))
            out["connections"] = keep
        elif k in ("experiment", "parameters", "subsystems", "ports", "summary", "report",
                   "study"):
            out[k] = _merge(out.get(k) or _ldict(), v or _ldict())
        elif k in ("outputs", "plots", "library"):
            lst = _llist_like(out.get(k) or [])
            for j, c in enumerate(out.get(k) or []):
                _append(lst, c, out.get(k), j)
            for j, c in enumerate(v or []):
                _append(lst, c, v, j)
            out[k] = lst
        else:
            out[k] = v
        out.lines[k] = over.lines.get(k, 0)
        out.files[k] = w.rsplit(":", 1)[0]
    return out


def _file_line(x: Any) -> tuple[str, int]:
    return (getattr(x, "file", "?"), getattr(x, "line", 0))


def _llist_like(src: Any) -> LList:
    lst = LList()
    lst.file, lst.line, lst.lines = getattr(src, "file", "?"), getattr(src, "line", 0), []
    lst.files = []  # type: ignore[attr-defined]
    return lst


def _append(dst: LList, item: Any, src: Any, j: int) -> None:
    dst.append(item)
    dst.lines.append(src.lines[j] if isinstance(src, LList) and j < len(src.lines) else 0)
    files = getattr(src, "files", None)
    dst.files.append(files[j] if files else getattr(src, "file", "?"))  # type: ignore


def _item_where(lst: Any, j: int) -> str:
    files = getattr(lst, "files", None)
    f = files[j] if files and j < len(files) else getattr(lst, "file", "?")
    ln = lst.lines[j] if isinstance(lst, LList) and j < len(lst.lines) else 0
    return f"{f}:{ln}"


# ----------------------------------------------------------------------- expressions


_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow, ast.USub: operator.neg,
        ast.UAdd: operator.pos}
_REF = re.compile(r"\$([A-Za-z_]\w*)|\$\{([A-Za-z_]\w*)\}")


def _to_quantity(v: Any, where: str) -> Any:
    if isinstance(v, pint.Quantity):
        return v
    try:
        mag, u = U.parse_quantity(v)
    except U.UnitError as exc:
        raise NetlistError(str(exc), where) from None
    return U.Q_(mag, U.unit(u)) if "degC" not in u and "degF" not in u else U.Q_(
        U.to_si(mag, u), "K")


def evaluate(value: Any, env: dict[str, tuple[Any, str]], where: str) -> Any:
    """Replace `$name` references in a value by subsystem parameters; a value that is an
    expression ("$stroke / 2", "2 * $bore") is evaluated with units."""
    if not isinstance(value, str) or "$" not in value:
        return value
    names = {m.group(1) or m.group(2) for m in _REF.finditer(value)}
    for n in names:
        if n not in env:
            raise NetlistError(f"'${n}' is not a parameter of this netlist", where,
                               did_you_mean(n, set(env)) or "declare it under parameters:")
    whole = _REF.fullmatch(value.strip())
    if whole:
        n = whole.group(1) or whole.group(2)
        return env[n][0]
    expr = _REF.sub(lambda m: f"__p_{m.group(1) or m.group(2)}", value)
    # numbers followed by units ("2 mm") become quantities
    expr = re.sub(r"(?<![\w.])(\d+\.?\d*(?:[eE][-+]?\d+)?)\s+([A-Za-z][\w*/^]*)",
                  lambda m: f"__q('{m.group(1)} {m.group(2)}')", expr)
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError:
        raise NetlistError(f"cannot read the expression '{value}'", where) from None

    def ev(node: ast.AST) -> Any:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return node.value
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.operand))
        if isinstance(node, ast.Name) and node.id.startswith("__p_"):
            return _to_quantity(env[node.id[4:]][0], where)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and \
                node.func.id == "__q" and len(node.args) == 1 and \
                isinstance(node.args[0], ast.Constant):
            return _to_quantity(node.args[0].value, where)
        raise NetlistError(f"'{value}': only numbers with units, $parameters and + - * / ** "
                           "are allowed in expressions", where)

    try:
        return ev(tree)
    except pint.DimensionalityError as exc:
        raise NetlistError(f"'{value}': {exc}", where) from None


def _valued(value: Any, env: dict[str, tuple[Any, str]], where: str) -> tuple[Any, str]:
    """(value, where): a plain `$name` keeps the place where that parameter was set."""
    if isinstance(value, str):
        m = _REF.fullmatch(value.strip())
        if m and (m.group(1) or m.group(2)) in env:
            return env[m.group(1) or m.group(2)]
    return evaluate(value, env, where), where


# ----------------------------------------------------------------------- expansion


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


class At(NamedTuple):
    """An override value with the place it was written (file:line), for messages."""

    value: Any
    where: str


class Overrides:
    """Parameter values set from outside (command line, Python API, a sweep's grid), by
    full name; a value given as `At(value, "file:line")` is reported at that place."""

    def __init__(self, values: dict[str, Any] | None = None, where: str = "--set"):
        self.values: dict[str, tuple[Any, str]] = {
            k: (v.value, v.where) if isinstance(v, At) else (v, where)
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
                raise NetlistError(f"{k}={v}: no such parameter", w,
                                   did_you_mean(k, self.known) or
                                   "write component.parameter, e.g. J1.J=0.2 kg*m^2")


def expand(doc: LDict, overrides: Overrides | None = None, prefix: str = "",
           bindings: dict[str, tuple[Any, str]] | None = None,
           start_bindings: dict[str, tuple[Any, str]] | None = None,
           _stack: tuple[str, ...] = ()) -> Expanded:
    """Replace subsystems by their components, resolve $parameters and ports."""
    overrides = overrides or Overrides()
    bindings = dict(bindings or {})
    start_bindings = dict(start_bindings or {})
    here = Path(getattr(doc, "dir", "."))
    # parameters of this (sub)system
    env: dict[str, tuple[Any, str]] = {}
    params = doc.get("parameters") or {}
    if not isinstance(params, dict):
        raise NetlistError("parameters: must be a mapping of name: value", _where(doc,
                                                                                 "parameters"))
    for n, v in params.items():
        w = _where(params, n)
        default = v.get("default") if isinstance(v, dict) else v
        env[n] = (default, w)
    for n, (v, w) in list(bindings.items()):
        if "." in n:
            continue
        if n not in env:
            raise NetlistError(f"'{n}' is not a parameter of the subsystem "
                               f"{prefix.rstrip('.') or doc.file}", w,
                               did_you_mean(n, set(env)) or
                               (f"its parameters: {', '.join(sorted(env))}" if env else
                                "it declares no parameters:"))
        env[n] = (v, w)
    for n in list(env):
        o = overrides.take(prefix + n)
        if o is not None:
            env[n] = o
    # evaluate parameter expressions in order (a parameter may use earlier ones)
    for n in list(env):
        v, w = env[n]
        env[n] = (evaluate(v, {k: env[k] for k in env if k != n}, w), w)
    subsystems = doc.get("subsystems") or {}
    libraries: list[tuple[Path, str]] = []
    for j, lib in enumerate(doc.get("library") or []):
        w = _item_where(doc["library"], j)
        f = w.rsplit(":", 1)[0]
        libraries.append(((Path(f).parent if f not in ("?", "") else here) / str(lib), w))
    comps = doc.get("components") or {}
    out = Expanded({}, [], {}, env, libraries)
    inner: dict[str, Expanded] = {}
    for name, spec in comps.items():
        w = _where(comps, name)
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][\w]*", name):
            raise NetlistError(f"component name '{name}' must be a plain identifier "
                               "(letters, digits, _)", w)
        if not isinstance(spec, dict):
            raise NetlistError(f"component '{name}' must be a mapping with type: and params:",
                               w)
        for k in spec:
            if k not in COMPONENT_KEYS:
                raise NetlistError(f"component '{name}': unknown key '{k}'", _where(spec, k),
                                   did_you_mean(k, COMPONENT_KEYS) or
                                   "use type:, params:, start:")
        tname = spec.get("type")
        if not isinstance(tname, str):
            raise NetlistError(f"component '{name}' has no type:", w)
        pvals = spec.get("params") or {}
        svals = spec.get("start") or {}
        if not isinstance(pvals, dict) or not isinstance(svals, dict):
            raise NetlistError(f"component '{name}': params: and start: must be mappings", w)
        path = prefix + name
        p_here = {k: _valued(v, env, _where(pvals, k)) for k, v in pvals.items()}
        s_here = {k: _valued(v, env, _where(svals, k)) for k, v in svals.items()}
        # values given from above for this component (dotted bindings)
        for k, v in bindings.items():
            if k.startswith(name + "."):
                p_here[k[len(name) + 1:]] = v
        for k, v in start_bindings.items():
            if k.startswith(name + "."):
                s_here[k[len(name) + 1:]] = v
        if tname in subsystems:
            # relative to the file that declares the subsystem (a base of an overlay)
            decl_file = _where(subsystems, tname).rsplit(":", 1)[0]
            decl_dir = Path(decl_file).parent if decl_file not in ("?", "") else here
            sub_file = decl_dir / str(subsystems[tname])
            if not sub_file.exists():
                raise NetlistError(f"subsystem {tname}: no such file {subsystems[tname]}",
                                   _where(subsystems, tname))
            key = str(sub_file.resolve())
            if key in _stack:
                raise NetlistError(f"subsystem {tname} contains itself", w)
            sub_doc = load_document(sub_file)
            sub = expand(sub_doc, overrides, path + ".", p_here, s_here, _stack + (key,))
            inner[name] = sub
            out.components.update(sub.components)
            out.connections += sub.connections
            out.libraries += sub.libraries
            out.instances[path] = str(sub_file)
            out.instances.update(sub.instances)
        else:
            cs = ComponentSpec(path, tname, {}, {}, w, str(spec.get("description", "")))
            cs.type_where = _where(spec, "type")  # type: ignore[attr-defined]
            for k, v in p_here.items():
                if "." in k:
                    raise NetlistError(f"'{k}': {name} is a component, not a subsystem", v[1])
                o = overrides.take(f"{path}.{k}")
                cs.params[k] = o if o is not None else v
            # overrides of parameters the netlist leaves at their defaults
            for k in overrides.matching(path):
                if k not in cs.params:
                    cs.params[k] = overrides.take(f"{path}.{k}")  # type: ignore[assignment]
            cs.start = s_here
            out.components[path] = cs

    def resolve(ref: Any, where: str) -> str:
        if not isinstance(ref, str) or "." not in ref:
            raise NetlistError(f"'{ref}' is not a port reference (write component.port)",
                               where)
        # an element of a port array may be written ports.2 (plain YAML) or ports[2]
        ref = re.sub(r"\.(\d+)$", r"[\1]", ref.strip())
        head, rest = ref.split(".", 1)
        if head in inner:
            sub = inner[head]
            if rest in sub.ports:
                return sub.ports[rest]
            cand = f"{prefix}{head}.{rest}"
            comp_part = cand.rsplit(".", 1)[0]
            if comp_part in sub.components:
                return cand
            raise NetlistError(f"subsystem instance '{head}' has no port '{rest}'", where,
                               did_you_mean(rest, set(sub.ports)) or
                               (f"its ports: {', '.join(sorted(sub.ports))}" if sub.ports
                                else "it exposes no ports: (add a ports: section)"))
        if head not in comps:
            raise NetlistError(f"'{ref}': no component '{head}'", where,
                               did_you_mean(head, set(comps)))
        return prefix + ref

    conns = doc.get("connections") or []
    if not isinstance(conns, list):
        raise NetlistError("connections: must be a list of [a.port, b.port] pairs",
                           _where(doc, "connections"))
    for j, c in enumerate(conns):
        w = _item_where(conns, j)
        if not isinstance(c, list) or len(c) < 2:
            raise NetlistError("a connection is a list of two or more ports, "
                               "e.g. [J1.flange_b, spring.flange_a]", w)
        out.connections.append(ConnectionSpec([resolve(r, w) for r in c], w))
    ports = doc.get("ports") or {}
    for n, ref in ports.items():
        out.ports[n] = resolve(ref, _where(ports, n))
    return out
