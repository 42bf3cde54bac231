"""Parameter and start values from a netlist, converted to SI after every check: the
kind (text, whole number, true/false, number, list), the choices, the dimension against
the declared unit (the message names component, parameter, expected and given unit),
finiteness and the declared range."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pint

from cdasys.components import units as U
from cdasys.components.base import Parameter

from .netlist import ComponentSpec, did_you_mean
from .yamlio import NetlistError, clip


def unit_text(q: Any, where: str) -> tuple[Any, str]:
    if isinstance(q, pint.Quantity):
        return q.magnitude, f"{q.units:~}" if str(q.units) != "dimensionless" else "1"
    try:
        return U.parse_quantity(q)
    except U.UnitError as exc:
        raise NetlistError(str(exc), where) from None


#: the largest port array, and the largest table, a parameter may size (bounded build
#: and compile time: docs/robustness.md)
MAX_PORTS = 256
MAX_TABLE = 20_000


def convert_value(comp: str, tname: str, pname: str, decl: Parameter, value: Any,
                  where: str, expected: str) -> Any:
    """One parameter value from the netlist, in SI, after every check."""
    label = f"{comp} ({tname}), parameter {pname}"
    if decl.kind == "str":
        return _text_value(label, decl, value, where)
    if decl.kind == "bool":
        if not isinstance(value, bool):
            raise NetlistError(f"{label}: expected true or false, got {clip(value)!r}", where)
        return value
    if decl.kind == "int":
        return _int_value(label, decl, value, where)
    if value is None:
        raise NetlistError(f"{label}: no value given", where,
                           f"write a number with a unit, e.g. '1 {U.pretty(expected)}'")
    if isinstance(value, bool):
        raise NetlistError(f"{label}: expected a number in {U.pretty(expected)}, got {value}",
                           where)
    mag, unit = unit_text(value, where)
    if decl.kind == "real" and np.ndim(mag) != 0:
        raise NetlistError(f"{label}: expected one number, got a list", where)
    if decl.kind == "array" and np.size(mag) == 0:
        raise NetlistError(f"{label}: expected a list of numbers, got an empty one", where)
    if not U.same_dimension(unit, expected):
        exp_dim = U.dimensionality(expected)
        got_dim = U.dimensionality(unit)
        hint = (f"write e.g. '{_fmt(mag)} {U.pretty(expected)}'" if unit == "1" else
                f"expected {_dims(exp_dim)}, got {_dims(got_dim)}")
        raise NetlistError(f"{label} must be in {U.pretty(expected)}, not "
                           f"'{_fmt(mag)} {U.pretty(unit)}'", where, hint)
    si = U.to_si(mag, unit)
    arr = np.atleast_1d(si)
    if not np.all(np.isfinite(arr)):
        raise NetlistError(f"{label}: not a finite number in SI units", where)
    lo, hi = decl.min, decl.max
    if lo is not None:
        bad = arr < lo if decl.min_inclusive else arr <= lo
        if np.any(bad):
            rel = ">=" if decl.min_inclusive else ">"
            raise NetlistError(f"{label} must be {rel} {_fmt(lo)} {U.pretty(expected)}, got "
                               f"{_fmt(mag)} {U.pretty(unit)}", where)
    if hi is not None and np.any(arr > hi):
        raise NetlistError(f"{label} must be <= {hi}, got {_fmt(mag)} {U.pretty(unit)}",
                           where)
    return si


def _text_value(label: str, decl: Parameter, value: Any, where: str) -> str:
    if isinstance(value, bool):
        raise NetlistError(f"{label}: expected text, got {value!r}", where,
                           "YAML reads on/off/yes/no as true/false: quote the text")
    if not isinstance(value, str):
        raise NetlistError(f"{label}: expected text, got {clip(value)!r}", where)
    if decl.choices and value not in decl.choices:
        raise NetlistError(f"{label}: '{clip(value)}' is not one of "
                           f"{', '.join(map(str, decl.choices))}", where,
                           did_you_mean(value, set(map(str, decl.choices))))
    return value


def _int_value(label: str, decl: Parameter, value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, str)) or \
            (isinstance(value, str) and not re.fullmatch(r"\s*[-+]?\d{1,18}\s*", value)):
        raise NetlistError(f"{label}: expected a whole number, got {clip(value)!r}", where)
    n = int(value)
    if decl.choices and n not in decl.choices:
        raise NetlistError(f"{label}: {n} is not one of "
                           f"{', '.join(map(str, decl.choices))}", where)
    if (decl.min is not None and n < decl.min) or (decl.max is not None and n > decl.max):
        raise NetlistError(f"{label} must be in [{decl.min}, {decl.max}], got {n}", where)
    return n


def _fmt(m: Any) -> str:
    return (f"{m:g}" if np.ndim(m) == 0 else "[" + ", ".join(f"{x:g}" for x in m) + "]")


def _dims(d: Any) -> str:
    s = str(d)
    return "1" if s == "dimensionless" else s


def start_value(spec: ComponentSpec, k: str, vd: Any, v: Any, w: str) -> Any:
    mag, u = unit_text(v, w)
    if not U.same_dimension(u, vd.unit):
        raise NetlistError(f"{spec.path}.{k}: start value must be in {U.pretty(vd.unit)}"
                           f", not '{_fmt(mag)} {U.pretty(u)}'", w)
    if np.size(mag) not in (1, vd.size) or (np.ndim(mag) and vd.size == 1):
        raise NetlistError(f"{spec.path}.{k}: start value has {np.size(mag)} elements, the "
                           f"variable {vd.size}", w)
    si = U.to_si(mag, u)
    if not np.all(np.isfinite(si)):
        raise NetlistError(f"{spec.path}.{k}: start value is not a finite number", w)
    for bound, bad, word in ((vd.min, np.less, "below its minimum"),
                             (vd.max, np.greater, "above its maximum")):
        if bound is not None and np.any(bad(si, bound)):
            raise NetlistError(f"{spec.path}.{k}: start value {_fmt(mag)} {U.pretty(u)} is "
                               f"{word} {bound:g} {U.pretty(vd.unit)}", w)
    return si
