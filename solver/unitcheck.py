"""Compile step 0: the unit check of a component's equations (every term of an equation in
one dimension, named with the component, its equation's source line and the units)."""

from __future__ import annotations

import sys
import traceback
from typing import Any

import numpy as np
import pint

from cdasys.components import fn
from cdasys.components import units as U
from cdasys.components.base import (
    Component,
    EquationDimensionError,
    Held,
    Port,
    TableInput,
    TableOutput,
    table_size,
)

from .usercode import user_call

# ----------------------------------------------------------------------- 0. unit check


def _si_quantity(value: Any, unit_text: str) -> Any:
    if value is None:
        return None
    return U.Q_(np.asarray(value, dtype=float) if np.ndim(value) else float(value),
                U.base_unit(unit_text))


def check_units(comp: Component) -> None:
    """Evaluate a component's equations on pint quantities; every equation must have one
    dimension on both sides. Raises EquationDimensionError naming the equation."""
    values: dict[str, Any] = {}
    for k, d in comp.param_decls().items():
        v = comp.param.get(k)
        if d.kind in ("real", "array") and v is not None and not isinstance(v, str):
            values[k] = _si_quantity(v, comp.param_unit(k))
        else:
            values[k] = v
    for k, d in comp.declarations.items():
        if isinstance(d, Held):
            values[k] = U.Q_(float(d.start) or 1.0, U.base_unit(d.unit))
    for k, d in comp.var_decls().items():
        s = comp.start.get(k)
        if s is None:
            s = d.nominal if d.nominal is not None else 1.0
        mag = np.full(d.size, float(np.ravel(s)[0]) or 1.0) if d.size > 1 else (float(s) or 1.0)
        values[k] = U.Q_(mag, U.base_unit(d.unit))
    for k, d in comp.port_decls().items():
        if isinstance(d, Port):
            views = []
            for _ in range(comp.port_size(k)):
                fv = {}
                for fname, f in d.connector.fields.items():
                    mag = np.full(f.size, 0.5) if f.size > 1 else 1.0
                    fv[fname] = U.Q_(mag, U.base_unit(f.unit))
                views.append(_View(fv))
            values[k] = views if comp.is_port_array(k) else views[0]
        else:
            mag = np.ones(comp.signal_size(k)) if comp.is_signal_vector(k) else 1.0
            values[k] = U.Q_(mag, U.base_unit(comp.unit_of(d)))
    for k, d in comp.declarations.items():
        if isinstance(d, (TableInput, TableOutput)):
            values[k] = U.Q_(np.ones(table_size(comp, d)), U.base_unit(comp.unit_of(d)))
    src = type(comp)
    with np.errstate(all="ignore"):
        try:
            eqs = user_call(comp, "equations", comp.evaluate, values, "check")
        except (pint.DimensionalityError, fn.DimensionMismatch, pint.OffsetUnitCalculusError
                ) as exc:
            line, text = _find_line(sys.exc_info()[2], src)
            raise EquationDimensionError(
                f"{comp.name} ({src.__name__}): dimension error in equation at line {line} "
                f"`{text}`: {_pint_msg(exc)}", where=comp.name) from None
        for e in eqs:
            dl, dr = fn.dims(e.lhs), fn.dims(e.rhs)
            zero = _is_zero(e.lhs) or _is_zero(e.rhs)
            if not fn.dims_equal(dl, dr) and not zero:
                raise EquationDimensionError(
                    f"{comp.name} ({src.__name__}): the two sides of `{e.describe()}` "
                    f"(line {e.line}) differ in dimension: left [{_d(dl)}], right [{_d(dr)}]",
                    where=comp.name)


class _View:
    def __init__(self, values: dict[str, Any]):
        self.__dict__.update(values)


def _is_zero(x: Any) -> bool:
    return isinstance(x, (int, float)) and x == 0


def _d(d: Any) -> str:
    s = str(d)
    return "1" if s == "dimensionless" else s


def _pint_msg(exc: Exception) -> str:
    if isinstance(exc, pint.DimensionalityError):
        d1 = _d(exc.dim1) if str(exc.dim1) else "1"
        d2 = _d(exc.dim2) if str(exc.dim2) else "1"
        return f"cannot combine [{d1}] with [{d2}]"
    return str(exc).splitlines()[0]


def _find_line(tb: Any, cls: type) -> tuple[int, str]:
    """The line of the component's own source nearest the failure."""
    files = set()
    for c in cls.__mro__:
        mod = sys.modules.get(c.__module__)
        if mod is not None and getattr(mod, "__file__", None):
            files.add(mod.__file__)
    best = (0, "?")
    for frame in traceback.extract_tb(tb):
        if frame.filename in files:
            best = (frame.lineno or 0, (frame.line or "").strip())
    return best
