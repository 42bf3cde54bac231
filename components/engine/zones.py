"""Compositions of the two zones of an SI cylinder, and the algebraic events on them.

Three lumps (air, fuel vapour, burned gas; `Xi = (fuel, burned)` mass fractions, air the
rest). Mass that burns takes the unburned zone's composition X_u and becomes its
products X_p: the fuel its air can burn turns into burned gas, the excess air (lean) or
excess fuel (rich) passes into the burned zone as it is::

    fb = min(f_u, a_u / AFR_st)             fuel converted per unit mass burned
    X_p = (f_u - fb, b_u + (1 + AFR_st) fb)

Functions accept numbers, numpy arrays and CasADi symbols (`fn`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .. import fn
from ..fluid.thermo import AFR_STOICH


def fuel_burned(f_u: Any, b_u: Any) -> Any:
    """Fuel converted per unit mass of unburned mixture of fuel fraction f_u and burned
    fraction b_u: all of it (lean) or what its air can burn (rich)."""
    a_u = 1.0 - f_u - b_u
    return fn.fmin(fn.fmax(f_u, 0 * f_u), fn.fmax(a_u, 0 * a_u) / AFR_STOICH)


def products(f_u: Any, b_u: Any) -> tuple[Any, Any, Any]:
    """(fuel converted per unit mass, fuel fraction, burned fraction) of the products."""
    fb = fuel_burned(f_u, b_u)
    return fb, f_u - fb, b_u + (1.0 + AFR_STOICH) * fb


def zones(v: dict[str, Any]) -> dict[str, Any]:
    """Masses and compositions of the zones from a cylinder's states (numbers)."""
    m = v["m_a"] + v["m_f"] + v["m_bg"]
    M_b = float(v["M_b"])
    MXb = np.asarray(v["MXb"], dtype=float).reshape(2)
    m_u = m - M_b
    un = np.array([v["m_f"], v["m_bg"]]) - MXb
    Xu = un / m_u if m_u > 0 else np.zeros(2)
    Xb = MXb / M_b if M_b > 0 else np.zeros(2)
    return {"m": m, "m_u": max(m_u, 0.0), "M_b": M_b, "Xu": Xu, "Xb": Xb}


def solve_T(f: Callable[[float], float], df: Callable[[float], float], T0: float) -> float:
    """Newton's method for a temperature, to round-off."""
    T = T0
    for _ in range(60):
        step = f(T) / df(T)
        T -= step
        if abs(step) < 1e-13 * T:
            break
    return T


__all__ = ["fuel_burned", "products", "zones", "solve_T", "AFR_STOICH"]
