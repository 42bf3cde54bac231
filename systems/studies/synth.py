"""Synthetic measured data: a pressure data set written from the model with chosen flame
multipliers, cycle-to-cycle variation and sensor noise, so that the calibration can be
tested where the truth is known (`cdasys synth SPEC`).

A spec file::

    description: synthetic data, known multipliers
    truth: {C_DE: 1.15, C_FKG: 1.5, C_TFS: 0.85, C_TLS: 1.3}
    cycles: 100                 # recorded cycles per point
    ccv: 0.03                   # cycle-to-cycle variation (see below)
    noise: 0.02 bar             # sensor noise, standard deviation per sample
    seed: 1
    cylinder: 2                 # the recorded cylinder
    points:
      n1000_b2_4cyl: {model: ../normal.yaml, speed: 1000 rpm, bmep: 2 bar}
      n2000_b4_egr:  {model: ../normal.yaml, speed: 2000 rpm, bmep: 4 bar,
                      set: {ecu.egr_table: "[...]"}}

For each point the full engine model runs to its periodic cycle with the true
multipliers in every cylinder; its converged cycle gives the gas exchange part of the
trace and the state at IVC (trapped mass, fuel, burned-gas fraction). Each recorded cycle
is then the closed cycle (IVC to EVO, `closed_cycle.py`, the same Cylinder) with the
turbulent flame speed and kernel growth multipliers of that cycle drawn as
C_TFS exp(ccv N1), C_FKG exp(ccv N2) (N1, N2 standard normal): turbulence and kernel
growth near the plug are the main sources of cycle-to-cycle variation in SI engines
(Heywood 1988, Sec. 9.4). Sensor noise is white, Gaussian, per sample.
"""

from __future__ import annotations

import math
import os
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..yamlio import LDict, NetlistError
from .closed_cycle import CCV_VARIED, MULTIPLIERS, ClosedCycle, ClosedCycleSpec, splice
from .pressure_data import si_value

SPEC_KEYS = {"description", "truth", "cycles", "ccv", "noise", "seed", "cylinder", "points",
             "engine_cycles"}


@dataclass
class SynthSpec:
    path: Path
    truth: dict[str, float]
    points: dict[str, dict[str, Any]]      # name -> {model: Path, overrides: {...}}
    cycles: int = 100
    ccv: float = 0.03
    noise: float = 2000.0                  # Pa
    seed: int = 1
    cylinder: int = 2
    description: str = ""
    where: dict[str, str] = field(default_factory=dict)
    #: None: each point's engine runs to its periodic steady state (the default); N: the
    #: engine runs N cycles and its last recorded cycle is used, steady or not (a quick
    #: data set: the IVC state is then a real engine state, not a periodic one)
    engine_cycles: int | None = None


def load_spec(path: str | Path) -> SynthSpec:
    from ..netlist import load_sections
    p = Path(path)
    doc = load_sections(p, SPEC_KEYS, "a synth spec is a mapping with truth: and points:")
    truth_raw = doc.get("truth") or {}
    truth = {}
    for m in MULTIPLIERS:
        v = truth_raw.get(m, 1.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v <= 0:
            raise NetlistError(f"truth.{m} must be a positive number",
                               truth_raw.where(m) if isinstance(truth_raw, LDict) else None)
        truth[m] = float(v)
    for k in truth_raw:
        if k not in MULTIPLIERS:
            raise NetlistError(f"truth.{k} is not a flame multiplier", truth_raw.where(k),
                               f"the multipliers: {', '.join(MULTIPLIERS)}")
    noise = 2000.0
    if "noise" in doc:
        noise = si_value(doc["noise"], "Pa", doc.where("noise"), "noise")
    pts = doc.get("points")
    if not isinstance(pts, LDict) or not pts:
        raise NetlistError("no points: section", f"{p}:1",
                           "points: {name: {model: ../normal.yaml, speed: ..., bmep: ...}}")
    points = {}
    for name, pd in pts.items():
        if not isinstance(pd, LDict) or not isinstance(pd.get("model"), str):
            raise NetlistError(f"point {name}: needs model: <netlist>", pts.where(name))
        model = (p.parent / pd["model"]).resolve()
        if not model.exists():
            raise NetlistError(f"point {name}: model file '{pd['model']}' not found",
                               pd.where("model"), f"the path is relative to {p.parent}/")
        from ..netlist import At
        ov: dict[str, Any] = {}
        for k in ("speed", "bmep"):
            if k in pd:
                ov[k] = At(pd[k], pd.where(k))
        sets = pd.get("set") or {}
        for k, v in sets.items():
            ov[str(k)] = At(v, sets.where(k) if isinstance(sets, LDict) else pd.where())
        points[str(name)] = {"model": model, "overrides": ov, "where": pts.where(name)}

    def num(k: str, default: float, cast: type) -> Any:
        v = doc.get(k, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0:
            raise NetlistError(f"{k} must be a non-negative number", doc.where(k))
        return cast(v)

    cycles = num("cycles", 100, int)
    if cycles < 1:
        raise NetlistError("cycles must be at least 1", doc.where("cycles"))
    engine_cycles = None
    if "engine_cycles" in doc:
        engine_cycles = num("engine_cycles", 0, int)
        if engine_cycles < 3:
            raise NetlistError("engine_cycles must be at least 3 (the recorded cycle is "
                               "the last whole one)", doc.where("engine_cycles"))
    return SynthSpec(p, truth, points, cycles, num("ccv", 0.03, float), noise,
                     num("seed", 1, int), num("cylinder", 2, int),
                     str(doc.get("description") or ""), engine_cycles=engine_cycles)


# -- one point (in a worker) ---------------------------------------------------------

def synth_point(name: str, model: str, overrides: dict[str, Any], truth: dict[str, float],
                cylinder: int, cycles: int, ccv: float, noise: float, seed: int,
                engine_cycles: int | None = None) -> dict[str, Any]:
    """Run the engine at one point (to its steady state, or `engine_cycles` cycles),
    then record `cycles` cycles of one cylinder.
    Returns {ok, point (dataset.yaml entry), theta, cycles (Pa), geometry} or an error;
    never raises."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    t0 = time.perf_counter()
    try:
        from ..model import load
        ov = dict(overrides)
        for k in range(1, 5):
            for m in MULTIPLIERS:
                ov[f"cyl{k}.{m}"] = truth[m]
        if engine_cycles:
            ov["experiment.cycles"] = engine_cycles
        mod = load(model, ov)
        c = f"cyl{cylinder}"
        if f"{c}.cyl" not in mod.components:
            raise ValueError(f"the model has no cylinder unit {c}")
        cyl = mod.components[f"{c}.cyl"]
        vin, vex = mod.components[f"{c}.valve_in"], mod.components[f"{c}.valve_ex"]
        names = [f"{c}.cyl.{v}" for v in ("p", "m_a", "m_f", "m_bg", "theta", "T")]
        names += ["ecu.spark", "ecu.vvt_in", "ecu.vvt_ex", "ecu.mode_out", "crank.w",
                  f"{c}.cyl.deac"]
        outs = list(dict.fromkeys(list(mod.experiment.outputs) + names))
        res = mod.simulate(outputs=outs, progress=False)
        eng = res.summary.get("engine") or {}
        if not eng.get("converged") and not engine_cycles:
            raise ValueError("the engine run did not reach a periodic cycle")
        if float(res[f"{c}.cyl.deac"][-1]) > 0.5:
            raise ValueError(f"cylinder {cylinder} is deactivated at this point")
        P = cyl.param
        deg = np.degrees
        spark = float(res["ecu.spark"][-1])
        ivc = float(deg(vin.param["theta_open"] + vin.param["duration"]
                        - res["ecu.vvt_in"][-1])) % 720.0          # local, 0..720
        evo = float(deg(vex.param["theta_open"] - res["ecu.vvt_ex"][-1]))
        ang = deg(res.angle)
        th = deg(res[f"{c}.cyl.theta"])
        step = math.degrees(mod.experiment.output_angle or math.radians(0.5))
        # the last cycle whose -360..360 window (around its firing TDC) was recorded:
        # TDC (global) = angle + (720 - theta) where theta passes IVC
        near = np.nonzero(np.abs(((th - ivc) + 360.0) % 720.0 - 360.0)
                          < 0.5 * step + 1e-6)[0]
        cand = [i for i in near if ang[i] + (720.0 - ivc) + 360.0 <= ang[-1] + 1e-6
                and ang[i] + (720.0 - ivc) - 360.0 >= ang[0]]
        if not cand:
            raise ValueError("the run is too short to record a full cycle")
        i0 = cand[-1]
        # the first grid angle at or after IVC, where the intake valve is shut
        while ((th[i0] - ivc) + 360.0) % 720.0 - 360.0 < -1e-9:
            i0 += 1
        tdc = ang[i0] + (720.0 - th[i0])
        theta = np.arange(-360.0, 360.0, step)
        p_eng = np.interp(tdc + theta, ang, res[f"{c}.cyl.p"])
        m_a, m_f, m_bg = (float(res[f"{c}.cyl.{v}"][i0]) for v in ("m_a", "m_f", "m_bg"))
        m = m_a + m_f + m_bg
        ivc_local = float(th[i0]) - 720.0
        cyc_w = res["crank.w"][(ang >= tdc - 360.0) & (ang <= tdc + 360.0)]
        speed = float(np.mean(cyc_w))
        geom = {k: float(P[n]) for k, n in (("bore", "B"), ("stroke", "S"), ("rod", "l_rod"),
                                            ("cr", "CR"))}
        spec = ClosedCycleSpec(
            name=name, **geom, speed=speed, spark=spark, ivc=math.radians(ivc_local),
            evo=math.radians(evo), p_ivc=float(res[f"{c}.cyl.p"][i0]), trapped_mass=m,
            fuel_fraction=m_f / m, burned_fraction=m_bg / m, T_wall=float(P["T_wall"]))
        cc = ClosedCycle(spec)
        rng = np.random.default_rng(seed)
        C0 = np.array([truth[k] for k in MULTIPLIERS])
        out = np.empty((cycles, len(theta)))
        for i in range(cycles):
            C = C0.copy()
            if ccv > 0:
                for j in CCV_VARIED:
                    C[j] *= math.exp(ccv * rng.standard_normal())
            thc, pc = cc.full(C)
            if not np.all(np.isfinite(pc)):
                raise ValueError(f"the closed cycle failed for multipliers {C}")
            out[i] = splice(theta, p_eng, thc, pc) + noise * rng.standard_normal(len(theta))
        point = {
            "mode": int(round(float(res["ecu.mode_out"][-1]))),
            "speed": f"{speed * 30 / math.pi:.3f} rpm",
            "bmep": f"{eng['BMEP']['value']:.4f} bar" if isinstance(eng.get("BMEP"), dict)
            else None,
            "cylinder": cylinder,
            "spark_advance": f"{math.degrees(spark):.4f} deg",
            "ivc": f"{ivc_local:.4f} deg", "evo": f"{evo:.4f} deg",
            "trapped_mass": f"{m * 1e6:.6f} mg", "fuel_mass": f"{m_f * 1e6:.6f} mg",
            "burned_gas_fraction": round(m_bg / m, 6),
            "engine_converged": bool(eng.get("converged")),
        }
        return {"ok": True, "point": point, "theta": theta, "cycles": out,
                "geometry": geom, "T_wall": float(P["T_wall"]),
                # how far the closed cycle (true multipliers) is from the engine's trace
                "engine_closed_error": float(np.max(np.abs(
                    splice(theta, p_eng, *cc.full(C0)) - p_eng))),
                "wall_time": time.perf_counter() - t0}
    except KeyboardInterrupt:
        raise
    except BaseException as exc:   # noqa: BLE001 - a failed point is reported, not a crash
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return {"ok": False, "error": f"{type(exc).__name__}: {msg}",
                "trace": traceback.format_exc(limit=6)}


def generate(spec: SynthSpec, out: Path, jobs: int = 0, scheduler: str | None = None,
             log: Any = print) -> dict[str, Any]:
    """Write the data set folder `out` (dataset.yaml and one CSV per point)."""
    from .parallel import Workers
    from .pressure_data import write_cycles
    out.mkdir(parents=True, exist_ok=True)
    names = list(spec.points)
    args = [(n, str(spec.points[n]["model"]), spec.points[n]["overrides"], spec.truth,
             spec.cylinder, spec.cycles, spec.ccv, spec.noise, spec.seed + 1000 * i,
             spec.engine_cycles)
            for i, n in enumerate(names)]
    t0 = time.perf_counter()
    with Workers(jobs or min(len(names), os.cpu_count() or 1), scheduler) as w:
        results = w.map(synth_point, args)
    failed = {n: r["error"] for n, r in zip(names, results) if not r.get("ok")}
    if failed:
        n, e = next(iter(failed.items()))
        raise NetlistError(f"point {n}: {e}", spec.points[n]["where"],
                           f"{len(failed)} of {len(names)} points failed")
    import yaml
    geom = results[0]["geometry"]
    doc: dict[str, Any] = {
        "description": spec.description or f"synthetic data from {spec.path.name}",
        "engine": {"bore": f"{geom['bore'] * 1e3:g} mm",
                   "stroke": f"{geom['stroke'] * 1e3:g} mm",
                   "rod": f"{geom['rod'] * 1e3:g} mm", "cr": geom["cr"],
                   "T_wall": f"{results[0]['T_wall']:g} K"},
        "points": {},
        "truth": spec.truth,
        "generated": {"spec": str(spec.path), "cycles": spec.cycles, "ccv": spec.ccv,
                      "noise": f"{spec.noise / 1e5:g} bar", "seed": spec.seed,
                      "engine_cycles": spec.engine_cycles or "steady state"},
    }
    for n, r in zip(names, results):
        write_cycles(out / f"{n}.csv", r["theta"], r["cycles"])
        doc["points"][n] = {"file": f"{n}.csv", **{k: v for k, v in r["point"].items()
                                                   if v is not None}}
        log(f"  {n}: closed cycle vs engine {r['engine_closed_error'] / 1e5:.3f} bar, "
            f"{r['wall_time']:.0f} s")
    (out / "dataset.yaml").write_text(
        "# written by cdasys synth: the model with known multipliers (truth:), "
        "cycle-to-cycle\n# variation and sensor noise\n"
        + yaml.safe_dump(doc, sort_keys=False, width=100))
    return {"points": len(names), "wall_time": time.perf_counter() - t0, "folder": out}
