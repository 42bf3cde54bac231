"""The figures of the MHSG study beyond the torque indices: the bound of what any
controller could reach at the point (from the run without MHSG torque;
components/mhsg/bound.py), each controller's gap to it, and the BSFC with the MHSG's
electric energy charged (the fuel benefit of CDA with the MHSG, docs/mhsg.md)."""

from __future__ import annotations

from typing import Any

import numpy as np

from cdasys.solver.results import Result

from ..model import Model

#: the efficiency at which the MHSG's net electric energy is charged to the engine:
#: generating it back at the crank through machine, inverter and battery (a 48V belt
#: starter-generator's generating efficiency of about 0.85-0.9 at part load, times a
#: battery round trip of about 0.95; the netlist's study: generation_efficiency)
GENERATION_EFFICIENCY = 0.8


def charged_bsfc(engine: dict[str, Any], idx: dict[str, Any], eta_gen: float
                 ) -> dict[str, float]:
    """The BSFC with the MHSG's net electric energy of the cycle (drawn from the battery)
    charged as the brake work that would generate it at `eta_gen`:
    BSFC_charged = m_fuel / (W_brake - E_el / eta_gen), per cycle."""
    def val(k: str) -> float | None:
        v = engine.get(k)
        v = v.get("value") if isinstance(v, dict) else v
        return float(v) if isinstance(v, (int, float)) else None
    mf, tb, n = val("fuel_per_cycle"), val("brake_torque"), val("speed")
    if mf is None or tb is None or not n:
        return {}
    W_b = 4 * np.pi * tb                           # J per cycle (brake torque, N m)
    E = float(idx.get("net_electric_energy", 0.0))
    W = W_b - E / eta_gen
    if W <= 0:
        return {}
    return {"BSFC": mf * 1e-6 / (W_b / 3.6e6) * 1e3,
            "BSFC_charged": mf * 1e-6 / (W / 3.6e6) * 1e3,
            "electric_power_charged": E / eta_gen / (120.0 / n)}


def study_bound(model: Model, res: Result, ctrl_name: str,
                machine: str = "mhsg") -> dict[str, Any]:
    """What any controller could reach at this point (components/mhsg/bound.py): the
    zero-lag TD bound, the PP bound and the lag bound (the machine's time constant at the
    cycle's mean speed), on the last cycle of the run without MHSG torque `res`: its
    brake torque, the MHSG's limit and speed."""
    from cdasys.components.mhsg.bound import bounds

    from .study import CYCLE, last_cycle  # (study imports this module)
    ctrl = model.components[ctrl_name]
    a = np.degrees(res.angle)
    period = float(res.time[-1] - np.interp(a[-1] - CYCLE, a, res.time))
    w = last_cycle(res, f"{machine}.w")
    tau = None
    mach = model.components.get(machine)
    if mach is not None and "tau_table" in mach.param:
        tau = float(np.interp(np.mean(np.abs(w)), np.atleast_1d(mach.param["tau_speeds"]),
                              np.atleast_1d(mach.param["tau_table"])))
    return bounds(last_cycle(res, "brake.tau"), last_cycle(res, f"{machine}.T_lim"), w,
                  float(ctrl.param["ratio"]), int(ctrl.param.get("n_cyl", 4)), tau=tau,
                  period=period)


def bound_gaps(runs: dict[str, dict[str, Any]], bound: dict[str, Any]) -> None:
    """Each controller's gap to the zero-lag TD bound (in reduction), and for the
    limit-aware one the share of the paper controller's gap that it closes."""
    b = bound["torque_deviation_reduction"]
    for m, idx in runs.items():
        if m != "none" and "torque_deviation_reduction" in idx:
            idx["gap_to_bound"] = b - idx["torque_deviation_reduction"]
    pa, la = runs.get("paper"), runs.get("limit_aware")
    if pa and la and b - pa["torque_deviation_reduction"] > 1e-9:
        la["bound_gap_closed"] = (la["torque_deviation_reduction"] -
                                  pa["torque_deviation_reduction"]) / \
            (b - pa["torque_deviation_reduction"])
