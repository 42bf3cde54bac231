"""The templates of a netlist that name cylinders (systems/engine.py describes them):
components named for a set (`cyl{all}`), ports and names with `{SET}`, and connections
repeated per cylinder (`{i}`, `{k}`, `{k+4}`, `{for: SET, connect: [...]}`)."""

from __future__ import annotations

import copy
import re
from typing import TYPE_CHECKING, Any

from .overlay import _append, _ldict, _llist_like, _merge, where_of
from .yamlio import LDict, LList, NetlistError, clip

if TYPE_CHECKING:
    from .engine import Engine

_TEMPLATE = re.compile(r"\{([A-Za-z_]\w*)\}")
_INDEX = re.compile(r"\{(i|k)\s*(?:([+-])\s*(\d{1,3}))?\}")


def _subst(obj: Any, repl: dict[str, Any]) -> Any:
    """A deep copy of a YAML value (keeping lines) with `{name}` replaced in its text (a
    value that is only `{name}` of a true/false placeholder becomes true/false)."""
    if isinstance(obj, str):
        for k, v in repl.items():
            if isinstance(v, bool):
                if obj.strip() == "{" + k + "}":
                    return v
                continue
            obj = obj.replace("{" + k + "}", v)
        return obj
    if isinstance(obj, dict):
        out = copy.copy(obj)
        for k in list(out):
            out[k] = _subst(obj[k], repl)
        return out
    if isinstance(obj, list):
        out = copy.copy(obj)
        out[:] = [_subst(x, repl) for x in obj]
        return out
    return obj


def _angle_text(deg: float) -> str:
    return f"{deg:.10g} deg"


def _index(m: re.Match[str], i: int, k: int) -> str:
    base = i if m.group(1) == "i" else k
    off = int(m.group(3) or 0) * (-1 if m.group(2) == "-" else 1)
    return str(base + off)


def expand_components(doc: LDict, eng: Engine | None) -> None:
    comps = doc.get("components")
    if not comps or not any(_TEMPLATE.search(str(n)) for n in comps):
        return
    out = _ldict(comps.file, comps.line)
    concrete: list[str] = []
    for name, spec in comps.items():
        w = where_of(comps, name)
        m = _TEMPLATE.search(name)
        if not m:
            concrete.append(name)
            continue
        if eng is None:
            raise NetlistError(f"component '{clip(name)}' is a template of the cylinders, "
                               "but the netlist has no engine: section", w,
                               "add engine: {cylinders: ..., firing_order: [...]}")
        for i in eng.members(m.group(1), w):
            cname = name[:m.start()] + str(i) + name[m.end():]
            if _TEMPLATE.search(cname) or not re.fullmatch(r"[A-Za-z_]\w*", cname):
                raise NetlistError(f"component template '{clip(name)}' must be a name with "
                                   "one {set}, e.g. cyl{all}", w)
            s = _subst(spec, {"i": str(i), "tdc": _angle_text(eng.tdc[i - 1]),
                              "fires": i not in eng.deactivated_throughout})
            out[cname] = _merge(out[cname], s, {"params", "start"}) if cname in out and \
                isinstance(out[cname], dict) and isinstance(s, dict) else s
            out.lines[cname] = comps.lines.get(name, comps.line)
            out.files[cname] = getattr(comps, "files", {}).get(name, comps.file)
    for name in concrete:
        spec = comps[name]
        out[name] = _merge(out[name], spec, {"params", "start"}) if name in out and \
            isinstance(out[name], dict) and isinstance(spec, dict) else spec
        out.lines[name] = comps.lines.get(name, comps.line)
        out.files[name] = getattr(comps, "files", {}).get(name, comps.file)
    doc["components"] = out


def _expand_port(ref: str, eng: Engine | None, w: str) -> list[str]:
    m = _TEMPLATE.search(ref)
    if not m:
        return [ref]
    if eng is None:
        raise NetlistError(f"'{clip(ref)}' names a set of cylinders, but the netlist has no "
                           "engine: section", w, "add engine: {cylinders: ..., ...}")
    out = []
    for i in eng.members(m.group(1), w):
        out += _expand_port(ref[:m.start()] + str(i) + ref[m.end():], eng, w)
    return out


def expand_connections(doc: LDict, eng: Engine | None) -> None:
    conns = doc.get("connections")
    if not conns or not any(isinstance(c, dict) or any("{" in str(r) for r in c)
                            for c in conns):
        return
    keep = _llist_like(conns)
    for j, c in enumerate(conns):
        w = where_of(conns, j)
        set_name = "all"
        if isinstance(c, dict):
            set_name = str(c.get("for", "all"))
            c = c["connect"]
        repeat = any(_INDEX.search(str(r)) for r in c)
        if not repeat and set_name != "all":
            raise NetlistError(f"a connection for: {set_name} has no {{i}} or {{k}} to "
                               "repeat", w, "write the cylinder's number as {i}, e.g. "
                               "cyl{i}.intake")
        if "{" not in "".join(map(str, c)):
            _append(keep, c, conns, j)
            continue
        if eng is None:
            raise NetlistError(f"the connection [{clip(', '.join(map(str, c)), 60)}] names "
                               "cylinders by template, but the netlist has no engine: "
                               "section", w, "add engine: {cylinders: ..., ...}")
        members = eng.members(set_name, w) if repeat else [0]
        for k, i in enumerate(members, start=1):
            ports: list[str] = []
            empty = False
            for r in c:
                r = _INDEX.sub(lambda m, i=i, k=k: _index(m, i, k), str(r)) if repeat \
                    else str(r)
                got = _expand_port(r, eng, w)
                empty = empty or not got
                ports += got
            if len(ports) < 2 and empty:
                continue         # a set with no members (no deactivated cylinders): none
            if len(ports) < 2:
                raise NetlistError(f"the connection [{clip(', '.join(map(str, c)), 60)}] "
                                   f"has fewer than two ports for cylinder {i}", w)
            _append(keep, LList_of(ports, conns, j), conns, j)
    doc["connections"] = keep


def LList_of(items: list[str], src: Any, j: int) -> LList:  # noqa: N802
    lst = _llist_like(src)
    lst.extend(items)
    ln = src.lines[j] if isinstance(src, LList) and j < len(src.lines) else src.line
    lst.lines = [ln] * len(items)
    return lst


def expand_names(v: Any, eng: Engine | None, w: str) -> Any:
    if isinstance(v, list):
        out = copy.copy(v)
        items: list[Any] = []
        for x in v:
            items += _expand_port(x, eng, w) if isinstance(x, str) else [
                expand_names(x, eng, w)]
        out[:] = items
        if isinstance(out, LList):
            out.lines = (list(v.lines) + [v.line] * len(items))[:len(items)]
        return out
    if isinstance(v, dict):
        out = copy.copy(v)
        for k in list(out):
            out[k] = expand_names(v[k], eng, where_of(v, k) if isinstance(v, LDict) else w)
        return out
    return v
