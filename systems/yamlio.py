"""YAML reading with line numbers, and with hard bounds.

Values are built with `yaml.safe_load` semantics (the SafeLoader's composer and its
constructor for scalars), but every mapping and list remembers the file and line of each
of its entries, so that any later error can say `models/cda.yaml:42`.

Whatever the text, reading it takes bounded time and memory (docs/robustness.md):

- the file size, the length of a value and the digits of a whole number are limited;
- lists and mappings nest at most `MAX_DEPTH` levels (counted through aliases, checked
  on the event stream before anything recursive runs);
- aliases are taken by reference: the size the document would have once every alias is
  expanded is computed once per anchor, and a document larger than `MAX_NODES` values
  (an "alias bomb") or an alias inside its own anchor is refused before anything is
  built; an alias is then the very value of its anchor (built once, shared);
- tags that `yaml.safe_load` would refuse or turn into other types (`!!set`, `!!omap`,
  `!foo`) are refused on lists and mappings as they are on plain values.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

import yaml

MAX_FILE_BYTES = 2_000_000
MAX_DEPTH = 32
MAX_NODES = 50_000
MAX_SCALAR = 100_000
MAX_INT_DIGITS = 18
#: libyaml's composer when it is there (the nesting is bounded before it runs)
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_MAP_TAG = "tag:yaml.org,2002:map"
_SEQ_TAG = "tag:yaml.org,2002:seq"


def clip(value: Any, n: int = 60) -> str:
    """A value as text for a message: one line, at most `n` characters."""
    s = " ".join(str(value).split())
    return s if len(s) <= n else s[: n - 3] + "..."


def did_you_mean(name: Any, options: Any) -> str | None:
    """ "did you mean 'x'?" for the option nearest `name`, or None."""
    m = difflib.get_close_matches(str(name), sorted(map(str, options)), n=1, cutoff=0.6)
    return f"did you mean '{m[0]}'?" if m else None


class NetlistError(Exception):
    """A problem in a netlist: message, file:line, and a hint to fix it. Printed as one
    line whatever the message holds."""

    def __init__(self, message: str, where: str | None = None, hint: str | None = None):
        super().__init__(message)
        self.message, self.where, self.hint = message, where, hint

    def __str__(self) -> str:
        s = f"{self.where}: {self.message}" if self.where else self.message
        s += f" ({self.hint})" if self.hint else ""
        return " ".join(s.split())


class LDict(dict):
    """A dict whose entries know where they were written (`where(key)`)."""

    file: str = "?"
    line: int = 1
    lines: dict[Any, int]

    def where(self, key: Any = None) -> str:
        ln = self.lines.get(key, self.line) if key is not None else self.line
        return f"{self.file}:{ln or self.line or 1}"


class LList(list):
    file: str = "?"
    line: int = 1
    lines: list[int]

    def where(self, i: int | None = None) -> str:
        ln = self.lines[i] if i is not None and i < len(self.lines) else self.line
        return f"{self.file}:{ln or self.line or 1}"


def _line(node: yaml.Node) -> int:
    return node.start_mark.line + 1


# ----------------------------------------------------------------------- bounds


def _check_depth(text: str, name: str) -> None:
    """Refuse deep nesting on the event stream (the composer is recursive); libyaml's
    parser when it is there (it gives up itself at 1000 levels: said as ours)."""
    depth = 0
    try:
        for ev in yaml.parse(text, Loader=_LOADER):
            if isinstance(ev, yaml.CollectionStartEvent):
                depth += 1
                if depth > MAX_DEPTH:
                    raise NetlistError(
                        f"lists and mappings nest deeper than {MAX_DEPTH} levels",
                        f"{name}:{ev.start_mark.line + 1}", "flatten the structure")
            elif isinstance(ev, yaml.CollectionEndEvent):
                depth -= 1
    except yaml.MarkedYAMLError as exc:
        if "nesting depth" in str(exc.problem or "") and exc.problem_mark is not None:
            raise NetlistError(f"lists and mappings nest deeper than {MAX_DEPTH} levels",
                               f"{name}:{exc.problem_mark.line + 1}",
                               "flatten the structure") from None
    except yaml.YAMLError:
        pass  # the composer reports the syntax error with its line


def _check_size(root: yaml.Node, name: str) -> None:
    """The size and depth of the document with every alias expanded, computed once per
    node (aliases are shared nodes): refuse alias bombs and recursive aliases."""
    memo: dict[int, tuple[int, int]] = {}
    active: set[int] = set()

    def walk(node: yaml.Node, depth: int) -> tuple[int, int]:
        key = id(node)
        if key in active:
            raise NetlistError("an alias refers to its own anchor (a recursive structure)",
                               f"{name}:{_line(node)}", "an alias may only repeat an "
                               "earlier, complete value")
        if key not in memo:
            size, height = 1, 1
            if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
                active.add(key)
                children = ([c for kv in node.value for c in kv]
                            if isinstance(node, yaml.MappingNode) else node.value)
                for c in children:
                    s, h = walk(c, depth + 1)
                    size += s
                    height = max(height, h + 1)
                    if size > MAX_NODES:
                        raise NetlistError(
                            f"the YAML expands to more than {MAX_NODES} values (aliases "
                            "repeat their anchor's whole content: an alias bomb?)",
                            f"{name}:{_line(node)}", "use fewer aliases")
                active.discard(key)
            memo[key] = (size, height)
        size, height = memo[key]
        if depth + height > MAX_DEPTH + 1:
            raise NetlistError(f"lists and mappings nest deeper than {MAX_DEPTH} levels "
                               "(counted through aliases)", f"{name}:{_line(node)}",
                               "flatten the structure")
        return size, height

    walk(root, 0)


def _scalar(node: yaml.ScalarNode, ctor: yaml.constructor.SafeConstructor, file: str) -> Any:
    where = f"{file}:{_line(node)}"
    if len(node.value) > MAX_SCALAR:
        raise NetlistError(f"a value of {len(node.value)} characters is too long "
                           f"(at most {MAX_SCALAR})", where)
    try:
        v = ctor.construct_object(node, deep=True)
    except yaml.constructor.ConstructorError as exc:
        raise NetlistError(f"YAML error: {clip(exc.problem, 120)}", where) from None
    except (ValueError, OverflowError) as exc:
        raise NetlistError(f"cannot read '{clip(node.value)}': {clip(exc, 100)}",
                           where) from None
    if isinstance(v, int) and not isinstance(v, bool) and len(str(abs(v))) > MAX_INT_DIGITS:
        raise NetlistError(f"the whole number '{clip(node.value, 30)}' is too large (at "
                           f"most {MAX_INT_DIGITS} digits)", where,
                           "write a number with an exponent, e.g. 1.5e20, or quote text")
    return v


# ----------------------------------------------------------------------- building


def _build(node: yaml.Node, ctor: yaml.constructor.SafeConstructor, file: str,
           memo: dict[int, Any] | None = None) -> Any:
    """Values with lines; an alias is the value of its anchor, built once and shared
    (expansion by reference: the work is linear in the text, whatever the aliases)."""
    memo = {} if memo is None else memo
    key = id(node)
    if key in memo:
        return memo[key]
    if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
        want = _MAP_TAG if isinstance(node, yaml.MappingNode) else _SEQ_TAG
        if node.tag != want:
            raise NetlistError(f"the YAML tag '{clip(node.tag, 40)}' is not supported",
                               f"{file}:{_line(node)}", "remove the tag")
    if isinstance(node, yaml.MappingNode):
        d = memo[key] = LDict()
        d.file, d.line, d.lines = file, _line(node), {}
        for knode, vnode in node.value:
            if knode.tag == "tag:yaml.org,2002:merge":
                raise NetlistError("YAML merge keys (<<) are not supported",
                                   f"{file}:{_line(knode)}")
            k = _build(knode, ctor, file, memo)
            if isinstance(k, (dict, list)):
                raise NetlistError("a key must be a plain value", f"{file}:{_line(knode)}")
            try:
                hash(k)
            except TypeError:
                raise NetlistError("a key must be a plain value",
                                   f"{file}:{_line(knode)}") from None
            if k in d:
                raise NetlistError(f"duplicate key '{clip(k)}'", f"{file}:{_line(knode)}",
                                   f"it is first set at line {d.lines[k]}")
            d[k] = _build(vnode, ctor, file, memo)
            d.lines[k] = _line(knode)
        return d
    if isinstance(node, yaml.SequenceNode):
        lst = memo[key] = LList()
        lst.file, lst.line, lst.lines = file, _line(node), []
        for item in node.value:
            lst.append(_build(item, ctor, file, memo))
            lst.lines.append(_line(item))
        return lst
    return _scalar(node, ctor, file)


def parse_yaml(text: str, name: str, empty: str = "the file is empty") -> Any:
    """YAML text to values with lines (LDict, LList), every bound checked; `name` is the
    file (or `--set NAME`) named in messages."""
    if len(text) > MAX_FILE_BYTES:
        raise NetlistError(f"{len(text)} characters is too large for a netlist (at most "
                           f"{MAX_FILE_BYTES})", f"{name}:1")
    _check_depth(text, name)
    try:
        node = yaml.compose(text, Loader=_LOADER)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else 1
        what = clip(exc.problem or "syntax error", 120)
        raise NetlistError(f"YAML syntax error: {what}", f"{name}:{line}",
                           "check indentation, colons and brackets") from None
    except yaml.YAMLError as exc:
        raise NetlistError(f"YAML error: {clip(exc, 120)}", f"{name}:1") from None
    if node is None:
        raise NetlistError(empty, f"{name}:1")
    _check_size(node, name)
    return _build(node, yaml.constructor.SafeConstructor(), name)


def load_value(text: str, name: str) -> Any:
    """One value written on the command line (`--set NAME=VALUE`), read as YAML with the
    same bounds as a file; text that is not YAML stays text."""
    try:
        return parse_yaml(text, name, empty="no value given")
    except NetlistError as exc:
        if exc.message.startswith("YAML syntax error"):
            return text
        exc.where = name
        raise


def path_kind(p: Path) -> str:
    """'file', 'dir', 'missing', or 'bad' for a name the system refuses (too long, a NUL
    byte): a path from a netlist is looked at without an exception."""
    try:
        if p.is_file():
            return "file"
        return "dir" if p.is_dir() else "missing"
    except (OSError, ValueError):
        return "bad"


def load_yaml(path: str | Path, display: str | None = None) -> Any:
    """Read a YAML file; NetlistError with file:line on a syntax error, a bound exceeded
    or a missing file."""
    p = Path(path)
    name = display or str(path)
    kind = path_kind(p)
    if kind in ("missing", "bad"):
        raise NetlistError(f"no such file: {clip(name, 120)}", hint="check the path")
    if kind == "dir":
        raise NetlistError(f"{clip(name, 120)} is a folder, not a netlist file")
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise NetlistError(f"the file is too large for a netlist ({p.stat().st_size} "
                               f"bytes, at most {MAX_FILE_BYTES})", f"{name}:1")
        text = p.read_text()
    except UnicodeDecodeError as exc:
        raise NetlistError(f"the file is not text (UTF-8): {clip(exc, 100)}",
                           f"{name}:1") from None
    except OSError as exc:
        raise NetlistError(f"cannot read {name}: {clip(exc, 120)}") from None
    return parse_yaml(text, name)
