"""Compressible flow through a restriction, shared by orifices, valves and throttles.

Isentropic nozzle (Heywood, Internal Combustion Engine Fundamentals, 1988, App. C),
written as an incompressible root times an expansion factor::

    m_flow = Cd A sqrt(2 rho_up) Y(pr, gamma_up) sroot(p_a - p_b)
    Y = Psi(pr_t) / sqrt(2 (1 - pr)),  Psi^2 = 2 gamma/(gamma - 1) q (q - pr_t),
    q = pr_t^(1/gamma),  pr = p_dn / p_up,  pr_t = max(pr, (2/(gamma+1))^(gamma/(gamma-1)))
    (the throat's ratio: choked below the critical ratio)

which equals the textbook form Cd A p_up / sqrt(R T_up) Psi(pr) for |p_a - p_b| >= dp_small
exactly. Y -> 1 as pr -> 1 (the incompressible orifice), so the law is smooth through
zero pressure difference, where the signed root is regularised in the manner of
Modelica.Fluid.Utilities.regRoot2: exact outside |dp| < dp_small, and inside an odd
polynomial that matches its value, slope and curvature at +-dp_small (C2, so the
integrator's higher orders see no jump; finite slope at zero: a linear laminar-like flow
for tiny dp). The upstream state (pressure, density, gamma) is the side with the higher
pressure, blended over the same band by a C2 smoothstep: outside the band the flow is
exactly the nozzle of the upstream side, in either direction.

Cost: two logs and two exps per restriction (no `pow` of a state-dependent exponent),
~70 operations against ~300 for the two directions computed separately before.

dp_small is a physical pressure scale, not a numerical guard: below it the flow is
linear in dp (the law's slope at zero, 45/32 Cd A sqrt(2 rho / dp_small), sets the
fastest filling time constant of the small volumes). Restrictions default to
DP_SMALL = 100 Pa: 0.1 % of atmospheric pressure, 1-2 % of the pressure differences
that drive intake and exhaust flows (5-50 kPa), so the flow error is confined to the
instants of reversal; see docs/pipeline.md for its effect on the results and the
step count.
"""

from __future__ import annotations

from typing import Any

from .. import fn

#: default regularisation band of the flow laws [Pa]
DP_SMALL = 100.0


def smoothstep(x: Any) -> Any:
    """C2 step of a normalised argument: 0 for x <= -1, 1 for x >= 1, the quintic
    1/2 + (15 x - 10 x^3 + 3 x^5)/16 between (value, slope and curvature continuous)."""
    y = fn.clip(x, -1.0, 1.0)
    y2 = y * y
    return 0.5 + y * (15.0 - y2 * (10.0 - 3.0 * y2)) / 16.0


def signed_root(dp: Any, d: Any) -> Any:
    """sign(dp) sqrt(|dp|) for |dp| >= d; inside, the odd polynomial
    dp / sqrt(d) (45/32 - 9/16 y^2 + 5/32 y^4), y = dp/d, which matches the root's value,
    slope and curvature at +-d (C2, monotonic, finite slope 45/32/sqrt(d) at zero)."""
    y = fn.clip(dp / d, -1.0, 1.0)
    y2 = y * y
    inner = dp / fn.sqrt(d) * (45.0 / 32.0 - y2 * (9.0 / 16.0 - 5.0 / 32.0 * y2))
    big = fn.sqrt(fn.fmax(fn.abs_(dp), d))
    return fn.if_else(fn.abs_(dp) < d, inner, big * fn.sign(dp))


def expansion_factor(pr: Any, gamma: Any) -> Any:
    """Y = Psi(max(pr, pr_crit)) / sqrt(2 (1 - pr)) of the isentropic nozzle at the
    pressure ratio pr = p_dn/p_up <= 1 (choked below the critical ratio pr_crit =
    (2/(gamma+1))^(gamma/(gamma-1))); Y(1) = 1, so that Cd A sqrt(2 rho_up dp) Y is the
    nozzle's mass flow."""
    g = gamma
    pr_a = fn.fmin(pr, 1.0 - 1e-7)
    l = fn.fmax(fn.log(pr_a), g / (g - 1.0) * fn.log(2.0 / (g + 1.0)))
    prc = fn.exp(l)                                   # the ratio at the throat
    q = fn.exp(l / g)                                 # prc^(1/gamma)
    return fn.sqrt(g / (g - 1.0) * q * (q - prc) / (1.0 - pr_a))


def two_way(CdA: Any, p_a: Any, T_a: Any, R_a: Any, gamma_a: Any, p_b: Any, T_b: Any,
            R_b: Any, gamma_b: Any, dp_small: Any) -> Any:
    """Mass flow from side a to side b (negative when it flows from b to a)."""
    dp = p_a - p_b
    s = smoothstep(dp / dp_small)
    p_up = s * p_a + (1.0 - s) * p_b
    p_dn = s * p_b + (1.0 - s) * p_a
    rho_up = s * p_a / (R_a * T_a) + (1.0 - s) * p_b / (R_b * T_b)
    g_up = s * gamma_a + (1.0 - s) * gamma_b
    Y = expansion_factor(p_dn / p_up, g_up)
    return CdA * fn.sqrt(2.0 * rho_up) * Y * signed_root(dp, dp_small)
