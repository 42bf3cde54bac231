"""Equations of a component (the component API, `base.py`): eq(), with the source line
of each equation for the messages, and der(), inStream() and time(), which resolve
against the evaluation in progress (a unit check or the build of the model)."""

from __future__ import annotations

import linecache
import sys
from dataclasses import dataclass
from typing import Any

from . import units as U

# --------------------------------------------------------------------------- equations


@dataclass
class Equation:
    lhs: Any
    rhs: Any
    label: str | None
    file: str
    line: int
    end_line: int | None = None
    col: int | None = None
    end_col: int | None = None

    @property
    def source(self) -> str:
        """The source text of the eq(...) call (its whole line when not known)."""
        if self.col is not None and self.end_line is not None and self.end_col is not None:
            lines = [linecache.getline(self.file, n) for n in range(self.line,
                                                                  self.end_line + 1)]
            if lines and all(lines):
                if len(lines) == 1:
                    text = lines[0][self.col:self.end_col]
                else:
                    text = lines[0][self.col:] + "".join(lines[1:-1]) + \
                        lines[-1][:self.end_col]
                text = " ".join(text.split())
                if text.startswith("eq(") and text.endswith(")"):
                    inner = text[3:-1]
                    parts = _split_args(inner)
                    if len(parts) >= 2:
                        return f"{parts[0]} = {parts[1]}"
                return text
        text = linecache.getline(self.file, self.line).strip()
        return text.rstrip(",")

    def describe(self) -> str:
        return self.label or self.source.replace("self.", "")


def _split_args(text: str) -> list[str]:
    """Split call arguments at top-level commas."""
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    if cur.strip():
        out.append(cur.strip())
    return out


def eq(lhs: Any, rhs: Any, label: str | None = None) -> Equation:
    """The equation lhs = rhs. Both sides must have the same dimension (and size)."""
    f = sys._getframe(1)
    line, end, col, end_col = f.f_lineno, None, None, None
    try:  # Python >= 3.11: the position of this very call in the source
        pos = list(f.f_code.co_positions())[f.f_lasti // 2]
        if pos[0] is not None:
            line, end, col, end_col = pos
    except (AttributeError, IndexError):
        pass
    return Equation(lhs, rhs, label, f.f_code.co_filename, line, end, col, end_col)


class _Context:
    """What der() and inStream() resolve against during one evaluation."""

    mode: str = "none"  # "check" | "build"
    der: Any = None
    instream: Any = None


_ctx = _Context()


def der(x: Any) -> Any:
    """Time derivative of a variable of this component."""
    if _ctx.mode == "check":
        return x / U.Q_(1.0, "s")
    if _ctx.mode == "build":
        return _ctx.der(x)
    raise RuntimeError("der() is only meaningful inside equations()")


def inStream(x: Any) -> Any:  # noqa: N802  (Modelica name)
    """The stream quantity that flows into this component through the port of `x`."""
    if _ctx.mode == "check":
        return x
    if _ctx.mode == "build":
        return _ctx.instream(x)
    raise RuntimeError("inStream() is only meaningful inside equations()")


def time() -> Any:
    """Simulation time, for sources."""
    if _ctx.mode == "check":
        return U.Q_(1.0, "s")
    return _ctx.time
