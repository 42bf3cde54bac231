"""Units for cdasys: one pint registry, parsing of values written with units, SI magnitudes.

Every parameter, variable and port field of a component declares a unit. Values in
netlists are text with a unit ("72 mm", "0.15 kg*m^2", "1000 rpm", "25 degC",
"[0, 1000, 2000] rpm"). Internally every number is held in SI base units (kg, m, s, K,
A, mol; angles in rad), so that equations are written without conversion factors.
"""

from __future__ import annotations

import re
from functools import cache
from typing import Any

import numpy as np
import pint

ureg = pint.UnitRegistry()
Q_ = ureg.Quantity

_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_LIST = re.compile(r"^\s*\[(.*)\]\s*(.*?)\s*$", re.S)


class UnitError(ValueError):
    """A unit that pint does not know, or a value whose dimension is wrong."""


@cache
def unit(text: str) -> pint.Unit:
    """The pint unit for a unit string ("1" or "" is dimensionless)."""
    text = (text or "1").strip()
    if text in ("1", "-"):
        return ureg.dimensionless
    try:
        return ureg.Unit(text)
    except Exception as exc:  # pint raises several types
        raise UnitError(f"unknown unit '{text}'") from exc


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


def parse_quantity(value: Any) -> tuple[Any, str]:
    """Split a netlist value into (magnitude, unit text).

    Accepts numbers (dimensionless), "72 mm", "1e-3", "[0, 1, 2] s" and lists of such
    strings ("[1 s, 2 s]" or a YAML list). Returns a float or a numpy array and the unit.
    Raises UnitError with a short reason when the text is not a number with a unit.
    """
    if isinstance(value, bool):
        raise UnitError(f"'{value}' is a boolean, not a number with a unit")
    if isinstance(value, (int, float)):
        return float(value), "1"
    if isinstance(value, (list, tuple)):
        mags, units = [], set()
        for item in value:
            m, u = parse_quantity(item)
            if np.ndim(m) != 0:
                raise UnitError("nested lists are not supported")
            mags.append(m)
            units.add(u)
        if len(units) > 1:
            # convert every element to the unit of the first
            first = parse_quantity(value[0])[1]
            conv = [Q_(m, unit(u)).to(unit(first)).magnitude for m, u in
                    (parse_quantity(v) for v in value)]
            return np.asarray(conv, dtype=float), first
        return np.asarray(mags, dtype=float), (units.pop() if units else "1")
    if not isinstance(value, str):
        raise UnitError(f"'{value}' is not a number with a unit")
    m = _LIST.match(value)
    if m:
        inner, u = m.group(1), m.group(2) or "1"
        try:
            mags = np.asarray([float(x) for x in inner.replace(",", " ").split()], dtype=float)
        except ValueError as exc:
            raise UnitError(f"'{value}' is not a list of numbers with a unit") from exc
        unit(u)
        return mags, u
    m = _NUMBER.match(value)
    if m:
        mag, u = float(m.group(1)), m.group(2) or "1"
        try:
            unit(u)
            return mag, u
        except UnitError:
            pass
    # an expression of numbers and units ("2 * 5000 N*m/rad"), parsed by pint's own
    # tokenizer (no Python eval)
    try:
        q = ureg.parse_expression(value)
    except Exception:
        q = None
    if isinstance(q, pint.Quantity) and np.ndim(q.magnitude) == 0:
        u = f"{q.units:~C}" if not q.dimensionless or q.units != ureg.dimensionless else "1"
        if "deg" in u and ("C" in u or "F" in u):
            raise UnitError(f"'{value}': write temperatures with an offset as '25 degC'")
        return float(q.magnitude), (u or "1")
    if isinstance(q, (int, float)) and not isinstance(q, bool):
        return float(q), "1"
    if m:
        raise UnitError(f"unknown unit '{m.group(2)}' in '{value}'")
    raise UnitError(f"'{value}' is not a number with a unit (write e.g. '72 mm')")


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
