"""YAML reading with line numbers.

Values are built with `yaml.safe_load` semantics (the SafeLoader's composer and its
constructor for scalars), but every mapping and list remembers the file and line of each
of its entries, so that any later error can say `models/cda.yaml:42`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


class NetlistError(Exception):
    """A problem in a netlist: message, file:line, and a hint to fix it."""

    def __init__(self, message: str, where: str | None = None, hint: str | None = None):
        super().__init__(message)
        self.message, self.where, self.hint = message, where, hint

    def __str__(self) -> str:
        s = f"{self.where}: {self.message}" if self.where else self.message
        return s + (f" ({self.hint})" if self.hint else "")


class LDict(dict):
    """A dict whose entries know where they were written (`where(key)`)."""

    file: str = "?"
    line: int = 0
    lines: dict[Any, int]

    def where(self, key: Any = None) -> str:
        ln = self.lines.get(key, self.line) if key is not None else self.line
        return f"{self.file}:{ln}"


class LList(list):
    file: str = "?"
    line: int = 0
    lines: list[int]

    def where(self, i: int | None = None) -> str:
        ln = self.lines[i] if i is not None and i < len(self.lines) else self.line
        return f"{self.file}:{ln}"


def _build(node: yaml.Node, ctor: yaml.constructor.SafeConstructor, file: str) -> Any:
    if isinstance(node, yaml.MappingNode):
        d = LDict()
        d.file, d.line, d.lines = file, node.start_mark.line + 1, {}
        for knode, vnode in node.value:
            if knode.tag == "tag:yaml.org,2002:merge":
                raise NetlistError("YAML merge keys (<<) are not supported",
                                   f"{file}:{knode.start_mark.line + 1}")
            k = _build(knode, ctor, file)
            if isinstance(k, (dict, list)):
                raise NetlistError("a key must be a plain value",
                                   f"{file}:{knode.start_mark.line + 1}")
            if k in d:
                raise NetlistError(f"duplicate key '{k}'", f"{file}:{knode.start_mark.line + 1}",
                                   f"it is first set at line {d.lines[k]}")
            d[k] = _build(vnode, ctor, file)
            d.lines[k] = knode.start_mark.line + 1
        return d
    if isinstance(node, yaml.SequenceNode):
        lst = LList()
        lst.file, lst.line, lst.lines = file, node.start_mark.line + 1, []
        for item in node.value:
            lst.append(_build(item, ctor, file))
            lst.lines.append(item.start_mark.line + 1)
        return lst
    return ctor.construct_object(node, deep=True)


def load_yaml(path: str | Path, display: str | None = None) -> Any:
    """Read a YAML file; NetlistError with file:line on a syntax error or a missing file."""
    p = Path(path)
    name = display or str(path)
    if not p.exists():
        raise NetlistError(f"no such file: {name}", hint="check the path")
    if p.is_dir():
        raise NetlistError(f"{name} is a folder, not a netlist file")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise NetlistError(f"cannot read {name}: {exc}") from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else 0
        what = (exc.problem or "syntax error").strip()
        raise NetlistError(f"YAML syntax error: {what}", f"{name}:{line}",
                           "check indentation, colons and brackets") from None
    except yaml.YAMLError as exc:
        raise NetlistError(f"YAML error: {exc}", name) from None
    if node is None:
        raise NetlistError("the file is empty", f"{name}:1")
    ctor = yaml.constructor.SafeConstructor()
    try:
        return _build(node, ctor, name)
    except yaml.constructor.ConstructorError as exc:
        line = exc.problem_mark.line + 1 if exc.problem_mark else 0
        raise NetlistError(f"YAML error: {exc.problem}", f"{name}:{line}") from None
