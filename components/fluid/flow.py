"""Compressible flow through a restriction, shared by orifices, valves and throttles.

Isentropic nozzle (Heywood, Internal Combustion Engine Fundamentals, 1988, App. C)::

    m_flow = Cd A p_up / sqrt(R T_up) * Psi(p_dn / p_up)
    Psi(pr) = sqrt(2 gamma/(gamma-1) (pr^(2/gamma) - pr^((gamma+1)/gamma)))
    pr is clamped at the critical ratio (2/(gamma+1))^(gamma/(gamma-1)): choked flow.

Reverse flow uses the state of the other side, blended smoothly through zero. Near zero
pressure difference the root is regularised (Psi = g/(g^2 + delta^2)^(1/4) with
g = Psi^2, delta = 2 dp_small / p_up), so the flow is smooth through zero with a finite
slope; the error is below 0.3 % for |p_up - p_dn| > 10 dp_small.
"""

from __future__ import annotations

from typing import Any

from .. import fn


def critical_ratio(gamma: Any) -> Any:
    return (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))


def psi2(pr: Any, gamma: Any) -> Any:
    """Psi^2 of the isentropic nozzle at pressure ratio pr = p_dn/p_up (not clamped)."""
    return 2.0 * gamma / (gamma - 1.0) * (pr ** (2.0 / gamma) - pr ** ((gamma + 1.0) / gamma))


def one_way(CdA: Any, p_up: Any, T_up: Any, R_up: Any, gamma: Any, p_dn: Any,
            dp_small: Any) -> Any:
    """Mass flow from up to down (>= 0 for p_up > p_dn; small negative below)."""
    pr = fn.fmax(p_dn / p_up, critical_ratio(gamma))
    g = psi2(pr, gamma)
    delta = 2.0 * dp_small / p_up
    return CdA * p_up / fn.sqrt(R_up * T_up) * fn.reg_root(g, delta)


def two_way(CdA: Any, p_a: Any, T_a: Any, R_a: Any, gamma_a: Any, p_b: Any, T_b: Any,
            R_b: Any, gamma_b: Any, dp_small: Any) -> Any:
    """Mass flow from side a to side b (negative when it flows from b to a).

    The two directions are blended by a smooth step over a few dp_small around zero
    (tanh: exact to 1e-9 beyond 10 dp_small), so the flow has no kink where it reverses
    with different states on the two sides; an integrator steps through a reversal."""
    fwd = one_way(CdA, p_a, T_a, R_a, gamma_a, p_b, dp_small)
    rev = one_way(CdA, p_b, T_b, R_b, gamma_b, p_a, dp_small)
    s = fn.step(p_a - p_b, dp_small)
    return s * fwd - (1.0 - s) * rev
