"""Netlist documents: one file read and its sections' shapes checked, then merged onto
the files it `extends:` (an overlay: entries replace or merge into the base, `remove:`
drops components with their connections, `disconnect:` drops connections).

Every file's sections are checked for their shape before anything is merged, so that a
scalar where a list belongs (`remove: J2`) or a list where a mapping belongs is an error
at its line, not a letter-by-letter walk. Merged entries keep the file and line they
were written in (`files`, `lines`), for messages that point into the right file.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from .yamlio import LDict, LList, NetlistError, clip, did_you_mean, load_yaml, path_kind

_NAME = re.compile(r"[A-Za-z_][\w.\[\]{}]*")
TOP_KEYS = {"description", "extends", "library", "subsystems", "parameters", "ports",
            "components", "remove", "connections", "disconnect", "experiment",
            "plots", "summary", "report", "study", "engine", "modes"}

_LIST_OF_NAMES = ("a list of names", "e.g. {key}: [J2, spring]")
#: section -> (python type, what it must be, an example)
SHAPES: dict[str, tuple[type, str, str]] = {
    "description": (str, "text", "description: Two inertias and a spring"),
    "library": (list, "a list of Python files", "library: [my_components.py]"),
    "subsystems": (dict, "a mapping of type name: netlist file",
                   "subsystems: {Segment: lib/segment.yaml}"),
    "parameters": (dict, "a mapping of name: value", "parameters: {J: 0.1 kg*m^2}"),
    "ports": (dict, "a mapping of exposed name: component.port",
              "ports: {flange_a: mass.flange_a}"),
    "components": (dict, "a mapping of name: {type, params}",
                   "components: {J1: {type: Inertia, params: {J: 1 kg*m^2}}}"),
    "remove": (list, "a list of component names", "remove: [J2]"),
    "connections": (list, "a list of connections", "connections: [[J1.flange_b, "
                    "spring.flange_a]]"),
    "disconnect": (list, "a list of connections of the base",
                   "disconnect: [[spring.flange_b, J2.flange_a]]"),
    "experiment": (dict, "a mapping of settings", "experiment: {stop_time: 1 s}"),
    "plots": (list, "a list of plots", "plots: [{title: Speeds, y: [J1.w]}]"),
    "summary": (list, "a list of signal names", "summary: [J1.w]"),
    "report": (dict, "a mapping", "report: {speed: crank.w}"),
    "study": (dict, "a mapping", "study: {type: mhsg}"),
    "engine": (dict, "a mapping of engine data",
               "engine: {cylinders: 4, firing_order: [1, 3, 4, 2], deactivated: [1, 4]}"),
    "modes": (dict, "a mapping of mode name: overlay", "modes: {cda: {components: ...}}"),
}
#: list sections and what each of their items must be
ITEMS: dict[str, tuple[type, str]] = {
    "library": (str, "a file name"),
    "remove": (str, "a component name"),
    "connections": (list, "a list of two or more ports, e.g. [J1.flange_b, "
                    "spring.flange_a]"),
    "disconnect": (list, "a list of two or more ports, e.g. [J1.flange_b, "
                   "spring.flange_a]"),
    "plots": (dict, "a mapping, e.g. {title: Speeds, y: [J1.w]}"),
    "summary": (str, "a signal name"),
}
#: mapping sections whose values must be text
TEXT_VALUES = {"subsystems": "a netlist file name", "ports": "an inner component.port"}


# ----------------------------------------------------------------------- places


def _ldict(file: str = "?", line: int = 1) -> LDict:
    d = LDict()
    d.file, d.line, d.lines = file, line, {}
    d.files = {}  # type: ignore[attr-defined]
    return d


def where_of(d: Any, key: Any = None) -> str:
    """file:line of an entry of a mapping or a list (merged entries keep their file)."""
    if isinstance(d, LDict):
        files = getattr(d, "files", {})
        f = files.get(key, d.file) if key is not None else d.file
        ln = d.lines.get(key, d.line) if key is not None else d.line
        return f"{f}:{ln or d.line or 1}"
    if isinstance(d, LList):
        return item_where(d, key) if key is not None else d.where()
    return "?"


def item_where(lst: Any, j: int) -> str:
    files = getattr(lst, "files", None)
    f = files[j] if files and j < len(files) else getattr(lst, "file", "?")
    ln = lst.lines[j] if isinstance(lst, LList) and j < len(lst.lines) else 0
    return f"{f}:{ln or getattr(lst, 'line', 1) or 1}"


def _llist_like(src: Any) -> LList:
    lst = LList()
    lst.file, lst.line, lst.lines = getattr(src, "file", "?"), getattr(src, "line", 1), []
    lst.files = []  # type: ignore[attr-defined]
    return lst


def _append(dst: LList, item: Any, src: Any, j: int) -> None:
    dst.append(item)
    ln = src.lines[j] if isinstance(src, LList) and j < len(src.lines) else 0
    dst.lines.append(ln or getattr(src, "line", 1))
    files = getattr(src, "files", None)
    dst.files.append(files[j] if files else getattr(src, "file", "?"))  # type: ignore


def _concat(*lists: Any) -> LList:
    out = _llist_like(lists[0] if lists and lists[0] else None)
    for lst in lists:
        for j, c in enumerate(lst or []):
            _append(out, c, lst, j)
    return out


# ----------------------------------------------------------------------- shapes


def normal_ref(ref: Any) -> str:
    """A port reference in one spelling: `tank.ports.1` and `tank.ports[1]` are the same."""
    return re.sub(r"\.(\d+)$", r"[\1]", "".join(str(ref).split()))


def check_sections(doc: LDict) -> None:
    """Every section of one file has the shape its readers expect."""
    for k in doc:
        if k not in TOP_KEYS:
            hint = did_you_mean(k, TOP_KEYS) or f"sections: {', '.join(sorted(TOP_KEYS))}"
            if k == "outputs":
                hint = "write it under experiment: {outputs: [...]}"
            elif k in ("model", "grid") and "grid" in doc:
                hint = "this is a sweep (model: and grid:): run it with cdasys sweep FILE"
            raise NetlistError(f"unknown section '{clip(k)}'", where_of(doc, k), hint)
    ext = doc.get("extends")
    if ext is not None and not isinstance(ext, str) and not (
            isinstance(ext, list) and ext and all(isinstance(b, str) for b in ext)):
        raise NetlistError("extends: takes a file name or a list of them",
                           where_of(doc, "extends"), "e.g. extends: lib/base.yaml")
    for k, (typ, what, example) in SHAPES.items():
        v = doc.get(k)
        if v is None:
            continue
        if not isinstance(v, typ) or isinstance(v, bool):
            raise NetlistError(f"'{k}' must be {what}, not {_kind(v)}", where_of(doc, k),
                               f"e.g. {example}")
        if isinstance(v, dict):
            for n in v:
                if not isinstance(n, str) or not _NAME.fullmatch(n):
                    raise NetlistError(f"{k}: '{clip(n)}' is not a name (letters, digits, "
                                       "_; dots for an inner component)", where_of(v, n))
        if k in ITEMS:
            _check_items(k, v)
        if k in TEXT_VALUES:
            for n, x in v.items():
                if not isinstance(x, str):
                    raise NetlistError(f"{k}: '{clip(n)}' must be {TEXT_VALUES[k]}, not "
                                       f"{_kind(x)}", where_of(v, n))
    if ext is None:
        for k in ("remove", "disconnect"):
            if doc.get(k):
                raise NetlistError(f"'{k}:' only changes a base netlist, and this file "
                                   "extends none", where_of(doc, k),
                                   f"add extends: base.yaml, or delete {k}:")


def _check_items(section: str, lst: list[Any]) -> None:
    typ, what = ITEMS[section]
    for j, item in enumerate(lst):
        if section == "connections" and isinstance(item, dict):
            _check_repeated(item, where_of(lst, j))
            continue
        ok = isinstance(item, typ) and not isinstance(item, bool)
        if ok and typ is list:
            ok = len(item) >= 2 and all(isinstance(r, str) for r in item)
        if not ok:
            raise NetlistError(f"{section}: each entry must be {what}, not "
                               f"{_kind(item)} '{clip(item, 40)}'", where_of(lst, j))


def _check_repeated(item: dict[str, Any], w: str) -> None:
    """A connection repeated over a set of cylinders: {for: SET, connect: [ports]}."""
    bad = set(item) - {"for", "connect"}
    c = item.get("connect")
    if bad or not isinstance(item.get("for", "all"), str) or not isinstance(c, list) or \
            len(c) < 2 or not all(isinstance(r, str) for r in c):
        raise NetlistError("connections: a mapping entry must be {for: SET, connect: [two or "
                           "more ports]}", w, "e.g. {for: firing, connect: "
                           "[manifold1.ports.{k+4}, cyl{i}.intake]}")


def _check_modes(modes: dict[str, Any], w: str) -> None:
    for name, ov in modes.items():
        wn = where_of(modes, name)
        if name not in ("all", "cda"):
            raise NetlistError(f"modes: '{clip(name)}' is not a mode", wn,
                               did_you_mean(name, ("all", "cda")) or "the modes: all, cda")
        if not isinstance(ov, LDict):
            raise NetlistError(f"modes: {name} must be a mapping of sections (an overlay)",
                               wn, "e.g. cda: {components: {valve: {params: {...}}}}")
        for k in ov:
            if k in ("extends", "remove", "disconnect", "modes", "engine"):
                raise NetlistError(f"modes: {name}: '{k}' cannot change with the mode",
                                   where_of(ov, k), "write it in the netlist itself")
        check_sections(ov)


def _kind(v: Any) -> str:
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, bool):
        return "true/false"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "text"
    return f"a {type(v).__name__}"


# ----------------------------------------------------------------------- documents


def _merge(base: Any, over: Any, deep: set[str] | None = None) -> Any:
    """Entries of `over` replace those of `base`; keys in `deep` merge recursively."""
    if not isinstance(base, dict) or not isinstance(over, dict):
        return over
    out = _ldict(getattr(base, "file", "?"), getattr(base, "line", 1))
    for src in (base, over):
        for k, v in src.items():
            if deep and k in deep and k in out and isinstance(out[k], dict) and \
                    isinstance(v, dict):
                out[k] = _merge(out[k], v)
            else:
                out[k] = v
            out.lines[k] = (src.lines.get(k, src.line) if isinstance(src, LDict) else
                            getattr(src, "line", 1))
            out.files[k] = (getattr(src, "files", {}).get(k, getattr(src, "file", "?")))
    return out


def load_document(path: str | Path, _stack: tuple[str, ...] = (),
                  mode: str | None = None) -> LDict:
    """A netlist file merged onto the files it extends (relative to its own folder).
    With `mode`, each file's `modes: {mode: overlay}` is applied right after that file
    (so the files that extend it still change what the mode sets)."""
    p = Path(path)
    key = str(p.resolve()) if path_kind(p) == "file" else str(p)
    doc = load_yaml(p, str(path))
    if not isinstance(doc, LDict):
        raise NetlistError("a netlist must be a mapping with components: and connections:",
                           f"{path}:1")
    check_sections(doc)
    if doc.get("modes") is not None:
        _check_modes(doc["modes"], where_of(doc, "modes"))
    base_names = doc.get("extends")
    if base_names is None:
        doc.dir = p.parent  # type: ignore[attr-defined]
        return _with_mode(doc, doc, mode)
    bases = base_names if isinstance(base_names, list) else [base_names]
    merged: LDict | None = None
    for b in bases:
        bp = p.parent / b
        w = where_of(doc, "extends")
        kind = path_kind(bp)
        if kind in ("missing", "bad"):
            raise NetlistError(f"extends a file that does not exist: {clip(b)}", w)
        if kind == "dir":
            raise NetlistError(f"extends {clip(b)}, which is a folder, not a netlist", w)
        bkey = str(bp.resolve())
        if bkey in _stack + (key,):
            raise NetlistError(f"{p.name} extends itself (through {clip(b)})", w,
                               "an overlay may not extend a file that extends it")
        bd = load_document(bp, _stack + (key,), mode)
        merged = bd if merged is None else apply_overlay(merged, bd)
    assert merged is not None
    out = apply_overlay(merged, doc)
    out.dir = p.parent  # type: ignore[attr-defined]
    out.base_dir = getattr(merged, "dir", p.parent)  # type: ignore[attr-defined]
    return _with_mode(out, doc, mode)


def _with_mode(out: LDict, own: LDict, mode: str | None) -> LDict:
    """`out` with the overlay of `mode` from this file's own modes: section."""
    modes = own.get("modes")
    if mode is None or not modes or modes.get(mode) is None:
        return out
    d = getattr(out, "dir", None)
    res = apply_overlay(out, modes[mode])
    res.dir = d if d is not None else getattr(out, "dir", Path("."))  # type: ignore
    if hasattr(out, "base_dir"):
        res.base_dir = out.base_dir  # type: ignore[attr-defined]
    return res


def apply_overlay(base: LDict, over: LDict) -> LDict:
    """`over` applied to `base` (both with their sections' shapes checked)."""
    out = _merge(base, _ldict())  # a copy that keeps the lines of the base
    out.dir = getattr(base, "dir", Path("."))  # type: ignore[attr-defined]
    for k, v in over.items():
        if k == "extends":
            continue
        w = where_of(over, k)
        if k == "components":
            out[k] = _overlay_components(base.get("components"), v)
        elif k == "remove":
            _remove(out, v)
        elif k == "disconnect":
            _disconnect(out, v)
        elif k in ("connections", "plots", "library", "summary"):
            out[k] = _concat(out.get(k), v)
        elif k in ("experiment", "parameters", "subsystems", "ports", "report", "study",
                   "engine", "modes"):
            out[k] = _merge(out.get(k) or _ldict(), v or _ldict())
        else:
            out[k] = v
        out.lines[k] = over.lines.get(k, over.line)
        out.files[k] = w.rsplit(":", 1)[0]
    return out


def _overlay_components(base: Any, over: Any) -> LDict:
    comps = _ldict(getattr(base, "file", "?"), getattr(base, "line", 1))
    for name, spec in (base or {}).items():
        comps[name] = spec
        comps.lines[name] = base.lines.get(name, base.line)
        comps.files[name] = where_of(base, name).rsplit(":", 1)[0]
    for name, spec in (over or {}).items():
        if name in comps and isinstance(comps[name], dict) and isinstance(spec, dict):
            comps[name] = _merge(comps[name], spec, {"params", "start"})
        else:
            comps[name] = spec
        comps.lines[name] = over.lines.get(name, over.line)
        comps.files[name] = over.file
    return comps


def _remove(out: LDict, names: list[str] | None) -> None:
    comps = out.get("components") or _ldict()
    for i, name in enumerate(names or []):
        if name not in comps:
            raise NetlistError(f"remove: no component '{clip(name)}' in the base netlist",
                               where_of(names, i), did_you_mean(name, set(comps)))
        del comps[name]
        conns = out.get("connections") or []
        keep = _llist_like(conns)
        for j, c in enumerate(conns):
            if not isinstance(c, list):
                _append(keep, c, conns, j)
                continue
            # only the removed component's ports leave a set; a set of two or more
            # remaining ports stays connected (a crank set without one cylinder)
            rest = [r for r in c if normal_ref(r).split(".")[0] != name]
            if len(rest) == len(c):
                _append(keep, c, conns, j)
            elif len(rest) >= 2:
                sub = _llist_like(c)
                sub.extend(rest)
                sub.lines = [getattr(c, "line", 1)] * len(rest)
                _append(keep, sub, conns, j)
        out["connections"] = keep


def _disconnect(out: LDict, drop: list[list[str]] | None) -> None:
    conns = out.get("connections") or []
    keep = _llist_like(conns)
    want = [sorted(map(normal_ref, d)) for d in drop or []]
    used = [False] * len(want)
    for j, c in enumerate(conns):
        key = sorted(map(normal_ref, c)) if isinstance(c, list) else None
        hit = next((i for i, d in enumerate(want) if d == key), None)
        if hit is None:
            _append(keep, c, conns, j)
        else:
            used[hit] = True
    for i, u in enumerate(used):
        if not u:
            raise NetlistError("disconnect: the base netlist has no connection "
                               f"[{clip(', '.join(map(str, drop[i])), 80)}]",  # type: ignore
                               where_of(drop, i), "write its ports as in the base, in any "
                               "order")
    out["connections"] = keep
