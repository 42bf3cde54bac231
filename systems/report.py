"""Engine results of a run: per-cylinder combustion indices of the last cycle, BMEP,
BSFC, convergence (the plots an engine engineer looks at first: `report_plots.py`).

Used for every run whose model holds `Cylinder` components (crank domain). The netlist
may name, under `report:`, the signals of the engine level::

    report:
      brake_torque: brake.tau      # torque at the crankshaft output
      speed: crank.w
      intake_pressure: [manifold1.p, manifold2.p]
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from cdasys.components.engine.analysis import Geometry, analyze_cycle, in_units
from cdasys.components.engine.control import EngineControl
from cdasys.components.engine.cylinder import Cylinder
from cdasys.solver.results import Result

CYCLE_DEG = 720.0


def cylinders(model: Any) -> dict[str, Cylinder]:
    return {n: c for n, c in model.components.items() if isinstance(c, Cylinder)}


def engine_outputs(model: Any) -> list[str]:
    """Signals the engine report needs (added to the run's outputs)."""
    names = []
    for n in cylinders(model):
        names += [f"{n}.{v}" for v in ("p", "m_inj", "m_air_in", "deac", "T", "T_u", "x_b")]
    names += report_only_outputs(model)
    rep = model.doc.get("report") or {}
    for k in ("brake_torque", "speed", "intake_pressure", "friction_torque",
              "exhaust_temperature"):
        v = rep.get(k)
        names += v if isinstance(v, list) else ([v] if v else [])
    return names


def report_only_outputs(model: Any) -> list[str]:
    """Signals the report reads but results.nc holds only if asked for: the cylinders'
    mass and burned gas (the trapped charge) and the accounts' integrals."""
    from .accounts import account_outputs
    names = [f"{n}.{v}" for n in cylinders(model) for v in ("m", "m_bg")]
    return list(dict.fromkeys(names + account_outputs(model)))


def cycle_window(res: Result, start_deg: float, end_deg: float) -> np.ndarray:
    a = np.degrees(res.angle)
    return (a >= start_deg - 1e-9) & (a <= end_deg + 1e-9)


def _cycle_mean(res: Result, name: str, sel: np.ndarray) -> float:
    a = res.angle[sel]
    return float(np.trapezoid(res[name][sel], a) / (a[-1] - a[0]))


def engine_report(model: Any, res: Result) -> dict[str, Any]:
    cyls = cylinders(model)
    if not cyls or res.angle is None:
        return {}
    a_end = float(np.degrees(res.angle[-1]))
    a_start = float(np.degrees(res.angle[0]))
    if a_end - a_start < CYCLE_DEG - 1e-6:
        return {"engine": {"note": "less than one cycle simulated"}}
    last = cycle_window(res, a_end - CYCLE_DEG, a_end)
    prev = cycle_window(res, a_end - 2 * CYCLE_DEG, a_end - CYCLE_DEG) if \
        a_end - a_start >= 2 * CYCLE_DEG - 1e-6 else None
    out: dict[str, Any] = {}
    per_cyl: dict[str, Any] = {}
    imep_change = []
    fuel = 0.0
    air = 0.0
    air_all = 0.0
    Vd_total = 0.0
    for name, c in cyls.items():
        P = c.param
        geom = Geometry(P["B"], P["S"], P["l_rod"], P["CR"])
        Vd_total += geom.Vd
        if f"{name}.p" not in res:
            continue
        th = np.degrees(res.angle[last] - P["theta_tdc"])
        idx = analyze_cycle(th, res[f"{name}.p"][last], geom)
        mf = res[f"{name}.m_inj"][last]
        ma = res[f"{name}.m_air_in"][last]
        d_fuel, d_air = float(mf[-1] - mf[0]), float(ma[-1] - ma[0])
        firing = d_fuel > 0
        if prev is not None and firing:
            thp = np.degrees(res.angle[prev] - P["theta_tdc"])
            ip = analyze_cycle(thp, res[f"{name}.p"][prev], geom)
            if abs(ip["IMEP_net"]) > 1e3:
                imep_change.append(abs(idx["IMEP_net"] / ip["IMEP_net"] - 1.0))
        fuel += d_fuel
        if firing:
            air += d_air         # the air of the firing cylinders (lambda)
        idx.update(_thermo_indices(c, res, name, last, th, d_fuel, idx, geom.Vd))
        entry = in_units(idx)
        entry["fuel_per_cycle"] = {"value": d_fuel * 1e6, "unit": "mg"}
        entry["air_per_cycle"] = {"value": d_air * 1e6, "unit": "mg"}
        entry.update(trapped_charge(res, name, last, th))
        if f"{name}.deac" not in res or float(np.mean(res[f"{name}.deac"][last])) < 0.5:
            air_all += d_air     # a deactivated cylinder's air is the loop's, recirculated
        per_cyl[name] = entry
    out["cylinders"] = per_cyl
    rep = model.doc.get("report") or {}
    eng: dict[str, Any] = {"fuel_per_cycle": {"value": fuel * 1e6, "unit": "mg"},
                           "air_per_cycle": {"value": air * 1e6, "unit": "mg"},
                           "displacement": {"value": Vd_total * 1e3, "unit": "l"}}
    tb = rep.get("brake_torque")
    sp = rep.get("speed")
    t_cyc = float(res.time[last][-1] - res.time[last][0])
    if sp and sp in res:
        w = _cycle_mean(res, sp, last)
        eng["speed"] = {"value": w * 60 / (2 * math.pi), "unit": "rpm"}
    if tb and tb in res:
        T = _cycle_mean(res, tb, last)
        eng["brake_torque"] = {"value": T, "unit": "N*m"}
        eng["BMEP"] = {"value": 4 * math.pi * T / Vd_total / 1e5, "unit": "bar"}
        power = T * 4 * math.pi / t_cyc
        eng["brake_power"] = {"value": power / 1e3, "unit": "kW"}
        if power > 0:
            eng["BSFC"] = {"value": fuel / (power * t_cyc) * 3.6e9, "unit": "g/kWh"}
        if prev is not None:
            Tp = _cycle_mean(res, tb, prev)
            eng["BMEP_change"] = {"value": abs(T - Tp) / max(abs(Tp), 1e-9), "unit": "1"}
    tf = rep.get("friction_torque")
    if tf and tf in res:
        eng["FMEP"] = {"value": 4 * math.pi * abs(_cycle_mean(res, tf, last)) / Vd_total / 1e5,
                       "unit": "bar", "note": f"cycle mean of {tf}"}
    te = rep.get("exhaust_temperature")
    if te and te in res:
        eng["exhaust_temperature"] = {"value": _cycle_mean(res, te, last), "unit": "K",
                                      "note": f"cycle mean of {te}"}
    ip = rep.get("intake_pressure")
    for n in (ip if isinstance(ip, list) else ([ip] if ip else [])):
        if n in res:
            eng.setdefault("MAP", {})[n] = {"value": _cycle_mean(res, n, last) / 1e5,
                                         "unit": "bar"}
    eta_v = volumetric_efficiency(model, air_all, Vd_total)
    if eta_v is not None:
        eng["volumetric_efficiency"] = eta_v
    if fuel > 0 and air > 0:
        from cdasys.components.fluid.thermo import AFR_STOICH
        eng["lambda"] = {"value": air / fuel / AFR_STOICH, "unit": "1"}
    from cdasys.components.engine.airpath import ElectricSupercharger
    for n, c in model.components.items():
        if isinstance(c, ElectricSupercharger) and f"{n}.P_el" in res:
            eng.setdefault(n, {})["electric_power"] = {"value": _cycle_mean(res, f"{n}.P_el", last),
                                          "unit": "W"}
            if f"{n}.speed" in res:
                eng[n]["speed"] = {"value": float(res[f"{n}.speed"][last][-1]) * 60 /
                                     (2 * math.pi), "unit": "rpm"}
            if f"{n}.margin" in res and float(res[f"{n}.speed"][last][-1]) > 0:
                mg = res[f"{n}.margin"][last]
                eng[n]["flow_to_choke_flow"] = {
                    "value": _cycle_mean(res, f"{n}.margin", last), "unit": "1",
                    "cycle_range": [float(mg.min()), float(mg.max())],
                    "note": f"cycle mean; the map spans {c.param['x_surge']:g} (surge) to "
                            "1 (choke)"}
    for n in ("ecu.egr_rate",):
        if n in res:
            eng["EGR_rate"] = {"value": float(res[n][last][-1]), "unit": "1"}
    if imep_change:
        eng["IMEP_change"] = {"value": max(imep_change), "unit": "1",
                              "note": "largest change of a firing cylinder's IMEP "
                                      "between the last two cycles"}
        eng["converged"] = bool(max(imep_change) < 1e-3)
    on_target = bmep_on_target(model, eng)
    if on_target is not None:
        eng["on_target"] = on_target
        eng["converged"] = bool(eng.get("converged", False) and on_target["value"])
    eng.update(engine_mode(model, res, list(per_cyl)))
    out["engine"] = eng
    out["report_text"] = report_text(per_cyl, eng)
    # energy, mass and species accounts of the last cycle (systems/accounts.py)
    from .accounts import accounts, accounts_text, accounts_window
    i0, i1 = accounts_window(model, res)
    acc = accounts(model, res, i0, i1)
    out["accounts"] = acc
    out["energy_closure"] = acc["energy_closure"]
    if "loop_species_closure" in acc:
        out["loop_species_closure"] = acc["loop_species_closure"]
    out["report_text"] += "\n" + accounts_text(acc)
    return out


def _thermo_indices(c: Cylinder, res: Result, name: str, last: np.ndarray, th: np.ndarray,
                    d_fuel: float, idx: dict[str, float], Vd: float) -> dict[str, float]:
    """Peak mean gas temperature, the model's own burn phases (x_b), and, for a firing
    cylinder of a medium with a heating value, the gross indicated efficiency W_gross /
    (m_fuel LHV) and the wall heat loss as a share of the fuel energy (LHV of the liquid
    fuel, `thermo.lower_heating_value`)."""
    from cdasys.components.engine.analysis import burn_phases
    out: dict[str, float] = {}
    if f"{name}.T" in res:
        out["T_max"] = float(res[f"{name}.T"][last].max())
    if f"{name}.x_b" in res:
        out.update(burn_phases(th, res[f"{name}.x_b"][last]))
        if d_fuel > 0 and f"{name}.T_u" in res:
            out.update(laminar_speed_fit(res[f"{name}.x_b"][last], res[f"{name}.T_u"][last],
                                         res[f"{name}.p"][last]))
    out["eta_gross"] = out["wall_heat_fraction"] = math.nan
    if d_fuel > 0 and c.param["medium"] == "engine_gas":
        from cdasys.components.fluid.thermo import lower_heating_value
        E_f = d_fuel * lower_heating_value(liquid=True)
        out["eta_gross"] = idx["IMEP_gross"] * Vd / E_f
        if f"{name}.Q_w" in res:
            q = res[f"{name}.Q_w"][last]
            out["wall_heat_fraction"] = -float(q[-1] - q[0]) / E_f
    return out


#: the local crank angle (deg, firing TDC = 0) where the trapped charge is read: after
#: the intake valve has closed (580 deg local, -140, with the default cams; -80 leaves
#: room for 60 deg of cam retard) and before the spark (or at the last sample before it)
TRAPPED_DEG = -80.0


def trapped_charge(res: Result, name: str, last: np.ndarray, th: np.ndarray
                   ) -> dict[str, Any]:
    """The charge the cylinder traps for its cycle: its mass and its burned-gas mass
    fraction (residual gas, internal and external EGR: the dilution the flame sees),
    read at TRAPPED_DEG before firing TDC, or just before the spark if that is earlier
    (the kernel's burned gas excluded). Empty without the signals."""
    if f"{name}.m" not in res or f"{name}.m_bg" not in res:
        return {}
    loc = (th + 360.0) % 720.0 - 360.0           # -360 .. 360, firing TDC at 0
    m, m_bg = res[f"{name}.m"][last], res[f"{name}.m_bg"][last]
    comp = np.flatnonzero((loc > -180.0) & (loc <= TRAPPED_DEG))
    if comp.size == 0:
        return {}
    i = comp[np.argmin(abs(loc[comp] - TRAPPED_DEG))]
    if f"{name}.x_b" in res:
        x_b = res[f"{name}.x_b"][last]
        lit = comp[x_b[comp] > 1e-6]
        if lit.size:                             # a spark before TRAPPED_DEG
            i = max(int(lit[0]) - 1, int(comp[0]))
    if m[i] <= 0:
        return {}
    return {"trapped_mass": {"value": float(m[i]) * 1e6, "unit": "mg"},
            "burned_gas_fraction": {"value": float(m_bg[i] / m[i]), "unit": "1",
                                    "note": f"of the trapped charge at {loc[i]:.0f} deg "
                                            "(residual gas and EGR)"}}


def volumetric_efficiency(model: Any, air: float, Vd_total: float) -> dict[str, Any] | None:
    """Air inducted per cycle (by the cylinders in use: a deactivated cylinder's is the
    closed loop's, recirculated) over the air the whole displacement holds at the
    conditions of the model's first Ambient (Heywood 1988 Eq. 2.27, referred to the
    atmosphere); None without an Ambient or air."""
    from cdasys.components.fluid.sources import Ambient
    from cdasys.components.fluid.thermo import LUMP_M, RU
    amb = next((c for c in model.components.values() if isinstance(c, Ambient)), None)
    if amb is None or air <= 0 or Vd_total <= 0:
        return None
    rho = float(amb.param["p"]) / (RU / LUMP_M["air"] * float(amb.param["T"]))
    return {"value": air / (rho * Vd_total), "unit": "1",
            "note": "air per cycle over the displacement's air at the ambient's p and T"}


#: the fit range of the Metghalchi-Keck laminar flame speed (components/engine/flame.py):
#: unburned gas 298-700 K, 0.4-50 atm
S_L_FIT_T, S_L_FIT_P = (298.0, 700.0), (0.4 * 101325.0, 50 * 101325.0)


def laminar_speed_fit(x_b: np.ndarray, T_u: np.ndarray, p: np.ndarray) -> dict[str, float]:
    """The burn against the laminar flame speed's fit range: the share of the cycle's
    burned mass (its increments of x_b) that burned with the unburned gas outside
    S_L_FIT_T or S_L_FIT_P (an extrapolation of the fit), and the largest unburned gas
    temperature while x_b is between 1 % and 99 %."""
    x_b, T_u, p = (np.asarray(v, dtype=float) for v in (x_b, T_u, p))
    dx = np.clip(np.diff(x_b), 0.0, None)
    mid = lambda v: 0.5 * (v[1:] + v[:-1])  # noqa: E731
    Tm, pm = mid(T_u), mid(p)
    out_of = (Tm < S_L_FIT_T[0]) | (Tm > S_L_FIT_T[1]) | (pm < S_L_FIT_P[0]) | \
        (pm > S_L_FIT_P[1])
    burn = (mid(x_b) > 0.01) & (mid(x_b) < 0.99)
    total = float(dx.sum())
    return {"S_L_outside_fit": float(dx[out_of].sum()) / total if total > 0 else 0.0,
            "T_u_max_burn": float(Tm[burn].max()) if burn.any() else math.nan}


#: how far the last cycle's BMEP may lie from the ECU's target in a converged run: the
#: larger of 0.02 bar and 1 % of the target (the ECU itself settles within bmep_tol)
BMEP_TARGET_TOL = (0.02, 0.01)


def bmep_on_target(model: Any, eng: dict[str, Any]) -> dict[str, Any] | None:
    """Whether the run's BMEP is at the target of its engine control (EngineControl with
    its throttle loop closed, Kp or Ki not 0): a run whose cycles repeat at another
    BMEP (an operating point lost) is not converged. None without such a control or a
    measured BMEP."""
    if "BMEP" not in eng:
        return None
    for c in model.components.values():
        if isinstance(c, EngineControl) and (c.param["Kp"] or c.param["Ki"]):
            target = float(c.param["BMEP_target"]) / 1e5
            tol = max(BMEP_TARGET_TOL[0], BMEP_TARGET_TOL[1] * abs(target))
            err = eng["BMEP"]["value"] - target
            return {"value": bool(abs(err) <= tol), "BMEP_target": target,
                    "unit": "1", "note": f"|BMEP - target| = {abs(err):.4f} bar "
                                         f"(at most {tol:.3f} bar)"}
    return None


def engine_mode(model: Any, res: Result, cyl_names: list[str]) -> dict[str, Any]:
    """The mode in effect at the end of the run (from the ECU's output, not the netlist's
    description) and the cylinders deactivated (their `deac` input >= 0.5)."""
    out: dict[str, Any] = {}
    from cdasys.components.engine.control import EngineControl
    for n, c in model.components.items():
        if isinstance(c, EngineControl):
            # the ECU's mode parameter when its output was not stored (a run that asked
            # for other signals): the number of cylinders in use of that mode
            m = res[f"{n}.mode_out"][-1] if f"{n}.mode_out" in res else \
                c._mode_outputs(c.param["mode"])["mode_out"]
            out["mode"] = {"value": int(round(float(m))), "unit": "1",
                           "note": "cylinders in use at the end of the run"}
            break
    deac = [c[:-4] if c.endswith(".cyl") else c for c in cyl_names
            if f"{c}.deac" in res and res[f"{c}.deac"][-1] >= 0.5]
    if out or deac:
        out["deactivated_cylinders"] = deac
    eng = getattr(model, "engine", None)
    if eng is not None:        # the netlist's engine data (systems/engine.py)
        out["engine_data"] = {
            "cylinders": eng.cylinders, "firing_tdc_deg": eng.tdc,
            "cda_cylinders": eng.deactivated, "mode_at_start": eng.mode,
            "switch_cycles": eng.switch_cycles,
            "skip_fire": {"from": eng.skip_from, "fire": eng.skip_fire} if eng.skip_fire
            else None}
    return out


def report_text(per_cyl: dict[str, Any], eng: dict[str, Any]) -> str:
    cols = [("IMEP_net", "bar"), ("IMEP_gross", "bar"), ("PMEP", "bar"), ("PcylMax", "bar"),
            ("CA_PcylMax", "deg"), ("MFB50", "deg"), ("burn_duration", "deg"),
            ("burned_gas_fraction", "1")]
    width = [max(13, len(c)) for c, _ in cols]
    lines = ["  cylinder    " + "  ".join(f"{c:>{w}s}" for (c, _), w in zip(cols, width))]
    for n, e in per_cyl.items():
        vals = []
        for (c, _), w in zip(cols, width):
            v = e.get(c, {}).get("value")
            vals.append(f"{v:{w}.3f}" if v is not None else f"{'-':>{w}s}")
        lines.append(f"  {n:10s}  " + "  ".join(vals))
    keys = ["speed", "BMEP", "brake_torque", "BSFC", "lambda", "FMEP", "exhaust_temperature",
            "volumetric_efficiency", "IMEP_change"]
    lines.append("  engine: " + ", ".join(
        f"{k.replace('_', ' ')} {eng[k]['value']:.4g} {eng[k]['unit']}" for k in keys
        if k in eng) + "".join(f", MAP {k} {v['value']:.4g} bar"
                               for k, v in eng.get("MAP", {}).items()))
    def _v(e: dict[str, Any], k: str) -> float:
        v = (e.get(k) or {}).get("value")
        return math.nan if v is None else float(v)
    out_fit = {n: e for n, e in per_cyl.items() if _v(e, "S_L_outside_fit") > 0.01}
    if out_fit:
        share = float(np.nanmax([_v(e, "S_L_outside_fit") for e in out_fit.values()]))
        T_hi = float(np.nanmax([_v(e, "T_u_max_burn") for e in out_fit.values()]))
        lines.append(f"  note: the laminar flame speed is extrapolated beyond its fit "
                     f"(Metghalchi-Keck: unburned gas 298-700 K, 0.4-50 atm) for up to "
                     f"{100 * share:.0f} % of the burn in {len(out_fit)} cylinder(s) "
                     f"(unburned gas up to {T_hi:.0f} K)")
    op = eng.get("mode")
    if op:
        deac = eng.get("deactivated_cylinders") or []
        ed = eng.get("engine_data") or {}
        n = ed.get("cylinders")
        lines.append(f"  mode: {op['value']}" + (f" of {n}" if n else "") + " cylinders" + (
            f" (deactivated: {', '.join(deac)})" if deac else " (all firing)") + (
            f"; skip-fire from cycle {ed['skip_fire']['from']}: "
            + " / ".join("-".join(map(str, f)) for f in ed["skip_fire"]["fire"])
            if ed.get("skip_fire") else "") + (
            f"; switches at cycles {', '.join(map(str, ed['switch_cycles']))}"
            if ed.get("switch_cycles") else ""))
    return "\n".join(lines)


def write_cylinder_table(per_cyl: dict[str, Any], path: Path) -> None:
    import csv

    from cdasys.solver.store import atomic_path
    if not per_cyl:
        return
    keys = list(next(iter(per_cyl.values())).keys())
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["cylinder"] + [f"{k} [{per_cyl[next(iter(per_cyl))][k]['unit']}]"
                                   for k in keys])
        for n, e in per_cyl.items():
            w.writerow([n] + [e[k]["value"] for k in keys])
