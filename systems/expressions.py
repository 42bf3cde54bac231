"""Values that refer to parameters: `$name` and expressions of numbers with units,
`$parameters` and `+ - * / **` ("0.5 * $m * $r ** 2", "2 * $bore").

Evaluated by walking Python's `ast` of the text (no `eval`), in bounded time: the text's
length and nesting are limited, whole numbers are taken as floats, an exponent must be a
plain number of at most `units.MAX_EXPONENT`, and every intermediate result must be a
finite number (`2 ** 2 ** 40` or `$m / 0` is an error naming the value, not a hang or a
traceback).
"""

from __future__ import annotations

import ast
import math
import operator
import re
from typing import Any

import numpy as np
import pint

from cdasys.components import units as U

from .yamlio import NetlistError, clip, did_you_mean

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow, ast.USub: operator.neg,
        ast.UAdd: operator.pos}
REF = re.compile(r"\$([A-Za-z_]\w*)|\$\{([A-Za-z_]\w*)\}")
_QUANTITY = re.compile(r"(?<![\w.])(\d+\.?\d*(?:[eE][-+]?\d+)?)\s+([A-Za-z][\w*/^]*)")


def to_quantity(v: Any, where: str) -> Any:
    """A parameter's value as a pint quantity (degC and degF as K)."""
    if isinstance(v, pint.Quantity):
        return v
    try:
        mag, u = U.parse_quantity(v)
    except U.UnitError as exc:
        raise NetlistError(str(exc), where) from None
    return U.Q_(mag, U.unit(u)) if "degC" not in u and "degF" not in u else U.Q_(
        U.to_si(mag, u), "K")


def _magnitude_ok(x: Any) -> bool:
    m = x.magnitude if isinstance(x, pint.Quantity) else x
    return bool(np.all(np.isfinite(np.asarray(m, dtype=float))))


class _Eval:
    """One expression's evaluation: `value` and `where` for the messages."""

    def __init__(self, value: str, env: dict[str, tuple[Any, str]], where: str):
        self.value, self.env, self.where = value, env, where

    def fail(self, why: str, hint: str | None = None) -> NetlistError:
        return NetlistError(f"'{clip(self.value)}': {why}", self.where, hint)

    def node(self, node: ast.AST) -> Any:
        if isinstance(node, ast.Expression):
            return self.node(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            return self.number(node.value)
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return self.binop(node)
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](self.node(node.operand))
        if isinstance(node, ast.Name) and node.id.startswith("__p_"):
            return to_quantity(self.env[node.id[4:]][0], self.where)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and \
                node.func.id == "__q" and len(node.args) == 1 and \
                isinstance(node.args[0], ast.Constant):
            return to_quantity(node.args[0].value, self.where)
        raise self.fail("only numbers with units, $parameters and + - * / ** are allowed "
                        "in expressions")

    def number(self, v: int | float) -> float:
        try:
            f = float(v)
        except OverflowError:
            raise self.fail("a number too large") from None
        if not math.isfinite(f):
            raise self.fail("a number too large")
        return f

    def binop(self, node: ast.BinOp) -> Any:
        a, b = self.node(node.left), self.node(node.right)
        if isinstance(node.op, ast.Pow):
            e = b.to("dimensionless").magnitude if isinstance(b, pint.Quantity) else b
            if np.ndim(e) != 0 or not math.isfinite(float(e)) or \
                    abs(float(e)) > U.MAX_EXPONENT:
                raise self.fail(f"the exponent {U.number_text(e)} is too large (at most "
                                f"{U.MAX_EXPONENT})")
            b = float(e)
        try:
            with np.errstate(all="raise"):
                r = _OPS[type(node.op)](a, b)
        except (ZeroDivisionError, FloatingPointError):
            raise self.fail("division by zero or a number out of range") from None
        except OverflowError:
            raise self.fail("a number too large") from None
        if not _magnitude_ok(r):
            raise self.fail("the result is not a finite number")
        return r


def evaluate(value: Any, env: dict[str, tuple[Any, str]], where: str) -> Any:
    """Replace `$name` references in a value by subsystem parameters; a value that is an
    expression ("$stroke / 2", "2 * $bore") is evaluated with units."""
    if not isinstance(value, str) or "$" not in value:
        return value
    names = {m.group(1) or m.group(2) for m in REF.finditer(value)}
    for n in sorted(names):
        if n not in env:
            raise NetlistError(f"'${n}' is not a parameter of this netlist", where,
                               did_you_mean(n, set(env)) or "declare it under parameters:")
    whole = REF.fullmatch(value.strip())
    if whole:
        return env[whole.group(1) or whole.group(2)][0]
    try:
        U.check_text(value, U.MAX_EXPRESSION, "expression")
    except U.UnitError as exc:
        raise NetlistError(f"'{clip(value)}': {exc}", where) from None
    expr = REF.sub(lambda m: f"__p_{m.group(1) or m.group(2)}", value)
    # numbers followed by units ("2 mm") become quantities
    expr = _QUANTITY.sub(lambda m: f"__q('{m.group(1)} {m.group(2)}')", expr)
    ev = _Eval(value, env, where)
    try:
        tree = ast.parse(expr.strip(), mode="eval")
    except (SyntaxError, ValueError, MemoryError, RecursionError):
        raise ev.fail("cannot read the expression", "write e.g. 2 * $bore") from None
    try:
        return ev.node(tree)
    except (pint.PintError, TypeError) as exc:
        raise ev.fail(clip(exc, 100)) from None


def valued(value: Any, env: dict[str, tuple[Any, str]], where: str) -> tuple[Any, str]:
    """(value, where): a plain `$name` keeps the place where that parameter was set."""
    if isinstance(value, str):
        m = REF.fullmatch(value.strip())
        if m and (m.group(1) or m.group(2)) in env:
            return env[m.group(1) or m.group(2)]
    return evaluate(value, env, where), where
