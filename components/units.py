"""Units for cdasys: one pint registry, parsing of values written with units, SI magnitudes.

Every parameter, variable and port field of a component declares a unit. Values in
netlists are text with a unit ("72 mm", "0.15 kg*m^2", "1000 rpm", "25 degC",
"[0, 1000, 2000] rpm"). Internally every number is held in SI base units (kg, m, s, K,
A, mol; angles in rad), so that equations are written without conversion factors.
"""

from __future__ import annotations

import math
import re
from functools import cache
from typing import Any

import numpy as np
import pint
from pint import pint_eval
from pint.util import string_preprocessor

ureg = pint.UnitRegistry()
Q_ = ureg.Quantity

_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_LIST = re.compile(r"^\s*\[(.*)\]\s*(.*?)\s*$", re.S)


class UnitError(ValueError):
    """A unit that pint does not know, or a value whose dimension is wrong."""


#: bounds on text handed to pint (docs/robustness.md): length of a unit, of a value
#: written as an expression, of a list of numbers; nesting of parentheses; the size of
#: an exponent (`x ** n`, `x ^ n`)
MAX_UNIT_TEXT = 200
MAX_EXPRESSION = 1000
MAX_LIST_TEXT = 100_000
MAX_PARENS = 20
MAX_EXPONENT = 100


def clip(value: Any, n: int = 60) -> str:
    """A value as text for a message: one line, at most `n` characters."""
    s = " ".join(str(value).split())
    return s if len(s) <= n else s[: n - 3] + "..."


def number_text(x: Any) -> str:
    """A number for a message: whole numbers in full (up to 15 digits), else 6 digits."""
    try:
        f = float(x)
    except (TypeError, ValueError, OverflowError):
        return clip(x, 20)
    if math.isfinite(f) and f == int(f) and abs(f) < 1e15:
        return str(int(f))
    return f"{f:.6g}"


def _guard(op: str, fn: Any) -> Any:
    def run(a: float, b: float) -> float:
        if op in ("**", "^"):
            if not math.isfinite(b) or abs(b) > MAX_EXPONENT:
                raise UnitError(f"the exponent {number_text(b)} is too large (at most "
                                f"{MAX_EXPONENT})")
        try:
            r = float(fn(a, b))
        except ZeroDivisionError:
            raise UnitError("division by zero") from None
        except (OverflowError, ValueError):
            raise UnitError("a number too large") from None
        if math.isinf(r) and math.isfinite(a) and math.isfinite(b):
            raise UnitError("a number too large")
        return r
    return run


_DRY_BIN = {k: _guard(k, f) for k, f in pint_eval._BINARY_OPERATOR_MAP.items()
            if k != "+/-"}
_DRY_BIN["**"] = _guard("**", lambda a, b: a ** b)


def _dry_token(tok: Any) -> float:
    if tok.type == 2:  # tokenize.NUMBER
        try:
            return float(tok.string)
        except ValueError:
            return 1.0
    return 1.0  # a unit name: its magnitude does not matter here


def check_text(text: str, limit: int = MAX_EXPRESSION, what: str = "value") -> None:
    """Refuse text that pint could not evaluate in bounded time: too long, too deeply
    parenthesised, or with an exponent or an intermediate number out of range (`2**2**40`
    would take hours). Evaluated once on floats, with every unit name taken as 1."""
    if len(text) > limit:
        raise UnitError(f"a {what} of {len(text)} characters is too long (at most {limit})")
    depth = 0
    for ch in text:
        depth += (ch == "(") - (ch == ")")
        if depth > MAX_PARENS:
            raise UnitError(f"parentheses nest deeper than {MAX_PARENS} levels")
    if "*" not in text and "^" not in text and "/" not in text:
        return
    try:
        tree = pint_eval.build_eval_tree(pint_eval.tokenizer(string_preprocessor(text)))
    except Exception:  # noqa: BLE001 - not an expression pint can read: said later
        return
    try:
        tree.evaluate(_dry_token, _DRY_BIN)
    except UnitError:
        raise
    except Exception:  # noqa: BLE001 - pint reports what it cannot read
        return


@cache
def unit(text: str) -> pint.Unit:
    """The pint unit for a unit string ("1" or "" is dimensionless)."""
    text = (text or "1").strip()
    if text in ("1", "-"):
        return ureg.dimensionless
    try:
        check_text(text, MAX_UNIT_TEXT, "unit")
    except UnitError as exc:
        raise UnitError(f"unit '{clip(text)}': {exc}") from None
    try:
        return ureg.Unit(text)
    except Exception as exc:  # noqa: BLE001 - pint raises several types
        raise UnitError(f"unknown unit '{clip(text)}'") from exc


@cache
def si_factor(text: str) -> tuple[float, float]:
    """(scale, offset) such that SI value = scale * value + offset for unit `text`."""
    u = unit(text)
    a = Q_(0.0, u).to_base_units().magnitude
    b = Q_(1.0, u).to_base_units().magnitude
    return float(b - a), float(a)


@cache
def base_unit(text: str) -> pint.Unit:
    """The SI base unit that values of `text` are stored in."""
    return Q_(1.0, unit(text)).to_base_units().units


def dimensionality(text: str) -> Any:
    return unit(text).dimensionality


def same_dimension(a: str, b: str) -> bool:
    return dimensionality(a) == dimensionality(b)


def _balanced(t: str) -> bool:
    depth = 0
    for ch in t:
        depth += (ch == "(") - (ch == ")")
        if depth < 0:
            return False
    return depth == 0


@cache
def pretty(text: str) -> str:
    """A short, readable form of a unit for messages and column headers."""
    t = (text or "1").strip()
    if t in ("", "1", "-"):
        return "1"
    while t.startswith("(") and t.endswith(")") and _balanced(t[1:-1]):
        t = t[1:-1].strip()
    if "(" in t:
        try:
            t = format(unit(t), "~C").replace("**", "^")
        except UnitError:
            pass
    return t or "1"


def _finite(mag: Any, value: Any) -> Any:
    try:
        ok = np.all(np.isfinite(np.asarray(mag, dtype=float)))
    except OverflowError:
        ok = False
    if not ok:
        raise UnitError(f"'{clip(value)}' is not a finite number")
    return mag if np.ndim(mag) else float(mag)


def parse_quantity(value: Any) -> tuple[Any, str]:
    """Split a netlist value into (magnitude, unit text).

    Accepts numbers (dimensionless), "72 mm", "1e-3", "[0, 1, 2] s" and lists of such
    strings ("[1 s, 2 s]" or a YAML list). Returns a float or a numpy array and the unit.
    Raises UnitError with a short reason when the text is not a finite number with a
    unit, or is out of the bounds of `check_text`.
    """
    if isinstance(value, bool):
        raise UnitError(f"'{value}' is a boolean, not a number with a unit")
    if isinstance(value, (int, float)):
        try:
            return _finite(float(value), value), "1"
        except OverflowError:
            raise UnitError(f"'{clip(value)}' is not a finite number") from None
    if isinstance(value, (list, tuple)):
        return _parse_list(value)
    if not isinstance(value, str):
        raise UnitError(f"'{clip(value)}' is not a number with a unit")
    if len(value) > MAX_LIST_TEXT:
        raise UnitError(f"a value of {len(value)} characters is too long (at most "
                        f"{MAX_LIST_TEXT})")
    m = _LIST.match(value)
    if m:
        inner, u = m.group(1), m.group(2) or "1"
        try:
            mags = np.asarray([float(x) for x in inner.replace(",", " ").split()], dtype=float)
        except ValueError as exc:
            raise UnitError(f"'{clip(value)}' is not a list of numbers with a unit") from exc
        unit(u)
        return _finite(mags, value), u
    m = _NUMBER.match(value)
    if m:
        mag, u = float(m.group(1)), m.group(2) or "1"
        try:
            unit(u)
            return _finite(mag, value), u
        except UnitError as exc:
            if "too long" in str(exc) or "too large" in str(exc) or "nest" in str(exc):
                raise
    return _parse_expression(value, m)


def _parse_list(value: list[Any] | tuple[Any, ...]) -> tuple[Any, str]:
    mags, units = [], set()
    for item in value:
        if isinstance(item, (list, tuple)):
            raise UnitError("nested lists are not supported")
        m, u = parse_quantity(item)
        if np.ndim(m) != 0:
            raise UnitError("nested lists are not supported")
        mags.append(m)
        units.add(u)
    if len(units) > 1:
        # convert every element to the unit of the first
        first = parse_quantity(value[0])[1]
        try:
            conv = [Q_(m, unit(u)).to(unit(first)).magnitude for m, u in
                    (parse_quantity(v) for v in value)]
        except pint.DimensionalityError:
            raise UnitError(f"the elements of '{clip(value)}' have different "
                            "dimensions") from None
        return np.asarray(conv, dtype=float), first
    return np.asarray(mags, dtype=float), (units.pop() if units else "1")


def _parse_expression(value: str, m: Any) -> tuple[Any, str]:
    """An expression of numbers and units ("2 * 5000 N*m/rad"), parsed by pint's own
    tokenizer (no Python eval), after the bounds of `check_text`."""
    try:
        check_text(value)
    except UnitError as exc:
        raise UnitError(f"'{clip(value)}': {exc}") from None
    try:
        q = ureg.parse_expression(value)
    except Exception:  # noqa: BLE001 - pint raises several types for text it cannot read
        q = None
    if isinstance(q, pint.Quantity) and np.ndim(q.magnitude) == 0:
        u = f"{q.units:~C}" if not q.dimensionless or q.units != ureg.dimensionless else "1"
        if "deg" in u and ("C" in u or "F" in u):
            raise UnitError(f"'{clip(value)}': write temperatures with an offset as "
                            "'25 degC'")
        return _finite(q.magnitude, value), (u or "1")
    if isinstance(q, (int, float)) and not isinstance(q, bool):
        return _finite(q, value), "1"
    if m:
        raise UnitError(f"unknown unit '{clip(m.group(2))}' in '{clip(value)}'")
    raise UnitError(f"'{clip(value)}' is not a number with a unit (write e.g. '72 mm')")


def to_si(magnitude: Any, unit_text: str) -> Any:
    """Convert a magnitude in `unit_text` to SI base units (handles degC offsets)."""
    scale, offset = si_factor(unit_text)
    return np.asarray(magnitude, dtype=float) * scale + offset if np.ndim(magnitude) else (
        float(magnitude) * scale + offset)


def from_si(magnitude: Any, unit_text: str) -> Any:
    scale, offset = si_factor(unit_text)
    return (np.asarray(magnitude, dtype=float) - offset) / scale


def check_dimension(given_unit: str, expected_unit: str) -> bool:
    return unit(given_unit).dimensionality == unit(expected_unit).dimensionality


_ANGLE_NAMES = {"radian", "degree", "revolution", "turn", "arcminute", "arcsecond"}


def is_angle(text: str) -> bool:
    """True for an angle unit (pint treats angles as dimensionless: tell them apart)."""
    u = unit(text)
    return u.dimensionless and any(name in _ANGLE_NAMES for name in u._units)


def is_time(text: str) -> bool:
    return unit(text).dimensionality == ureg.second.dimensionality
