"""The torque indices of the MHSG study (physics notes, section 2), on one cycle sampled
on a uniform crank-angle grid (0.5 deg: 1440 points per 720 deg).

    torque deviation   TD = RMS over the cycle of T(theta) - T(theta - 180 deg)
    peak-to-peak       PP = max T - min T
    reduction rate     1 - index(with MHSG) / index(without)
    MHSG average power mean over the cycle of |T_m w_m|  (no credit for regeneration),
                       with its motoring and generating parts, and the net electric
                       energy of the cycle
"""

from __future__ import annotations

from typing import Any

import numpy as np

QUARTER = 0.25  # 180 deg of a 720 deg cycle


def torque_deviation(T: np.ndarray) -> float:
    """RMS of T(theta) - T(theta - 180 deg) for T on a uniform grid over one cycle."""
    n = len(T)
    k = int(round(QUARTER * n))
    return float(np.sqrt(np.mean((T - np.roll(T, k)) ** 2)))


def peak_to_peak(T: np.ndarray) -> float:
    return float(np.max(T) - np.min(T))


def mhsg_power(tau_m: np.ndarray, w_m: np.ndarray, P_el: np.ndarray | None = None,
               t: np.ndarray | None = None) -> dict[str, float]:
    """Average |P| (W), its motoring and generating parts, and the net electric energy
    of the cycle (J, from P_el over t; positive: drawn from the battery)."""
    P = tau_m * w_m
    out = {"mhsg_average_power": float(np.mean(np.abs(P))),
           "motoring_power": float(np.mean(np.maximum(P, 0.0))),
           "generating_power": float(np.mean(np.minimum(P, 0.0)))}
    if P_el is not None and t is not None:
        out["net_electric_energy"] = float(np.trapezoid(P_el, t))
    return out


def reductions(without: dict[str, float], with_: dict[str, float]) -> dict[str, Any]:
    return {"torque_deviation_reduction": 1.0 - with_["torque_deviation"]
            / without["torque_deviation"],
            "peak_to_peak_reduction": 1.0 - with_["peak_to_peak"] / without["peak_to_peak"]}
