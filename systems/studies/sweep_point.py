"""One point of a sweep, run in a worker process (sweep.py): the model's MHSG
study (or a single run), the reference model's run, and the point's row of the table."""

from __future__ import annotations

import time
import traceback
from pathlib import Path
from typing import Any

# the columns of the table per controller (from the study's indices)
INDEX_COLUMNS = [("torque_deviation_reduction", "1"), ("peak_to_peak_reduction", "1"),
                 ("mhsg_average_power", "kW"), ("torque_deviation", "N*m"),
                 ("peak_to_peak", "N*m"), ("mhsg_within_limits", "-"),
                 ("gap_to_bound", "1"), ("bound_gap_closed", "1"),
                 ("peak_to_peak_bound_reduction", "1"), ("target_beyond_limit_share", "1"),
                 ("lag_torque_deviation_reduction", "1"), ("BSFC", "g/kWh"),
                 ("BSFC_charged", "g/kWh"), ("electric_power_charged", "kW")]
ENGINE_COLUMNS = [("BMEP", "bar"), ("BSFC", "g/kWh"), ("converged", "-")]


# -- one point ------------------------------------------------------------------------

def run_point(model: str, overrides: dict[str, Any], folder: str,
              reference: str | None = None) -> dict[str, Any]:
    """Run one operating point (in a worker process): the model's MHSG study when it has
    one, else a single run; with a `reference` model, that model too at the same
    overrides (`reference.BSFC`, and each controller's `fuel_benefit` = 1 -
    BSFC_charged / reference BSFC). Returns the row of the table; never raises (an error
    is a row with `error`)."""
    t0 = time.perf_counter()
    ov = dict(overrides)
    methods = ov.pop("__methods__", None)
    try:
        from ..model import load
        m = load(model, ov)
        row: dict[str, Any] = {}
        units: dict[str, str] = {}
        if m.doc.get("study"):
            from .study import run_mhsg_study
            s = run_mhsg_study(model, Path(folder), ov, methods=methods, progress=False)
            # the bound (what any controller could reach) as a column group of its own
            by = {**s["controllers"], **({"bound": s["bound"]} if s.get("bound") else {})}
            for meth, idx in by.items():
                for k, u in INDEX_COLUMNS:
                    if k in idx:
                        row[f"{meth}.{k}"] = idx[k]["value"]
                        units[f"{meth}.{k}"] = u
            eng = (s.get("engine") or {}).get("none") or {}
        else:
            from ..run import write_run
            res = m.simulate(progress=False)
            write_run(m, res, Path(folder))
            eng = res.summary.get("engine") or {}
            if not eng:     # not an engine: the final value of each summary figure
                for n, f in (res.summary.get("figures") or {}).items():
                    row[f"{n}.final"] = f["final"]
                    units[f"{n}.final"] = f["unit"]
        row.update(_engine_columns(eng, "engine", units))
        if reference:
            row.update(_reference_row(reference, ov, Path(folder) / "reference", row,
                                      units))
        return {"ok": True, "row": row, "units": units,
                "wall_time": time.perf_counter() - t0}
    except KeyboardInterrupt:
        raise
    except BaseException as exc:   # noqa: BLE001 - a failed point is a result, not a crash
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return {"ok": False, "error": f"{type(exc).__name__}: {msg}",
                "trace": traceback.format_exc(limit=6), "wall_time": time.perf_counter() - t0}


def _engine_columns(eng: dict[str, Any], prefix: str, units: dict[str, str]
                    ) -> dict[str, Any]:
    """The ENGINE_COLUMNS of an engine summary as `<prefix>.<figure>` (their units into
    `units`)."""
    out: dict[str, Any] = {}
    for k, u in ENGINE_COLUMNS:
        if k in eng:
            out[f"{prefix}.{k}"] = eng[k]["value"] if isinstance(eng[k], dict) else eng[k]
            units[f"{prefix}.{k}"] = u
    return out


def _reference_row(reference: str, ov: dict[str, Any], folder: Path, row: dict[str, Any],
                   units: dict[str, str]) -> dict[str, Any]:
    """The reference model's run at this point: its BSFC and converged flag, and the
    fuel benefit of each controller of the row (BSFC_charged against it)."""
    from ..model import load
    from ..run import write_run
    ref = load(reference, ov)
    res = ref.simulate(progress=False)
    write_run(ref, res, folder)
    out = _engine_columns(res.summary.get("engine") or {}, "reference", units)
    b = out.get("reference.BSFC")
    if isinstance(b, (int, float)) and b > 0:
        for k in list(row):
            if k.endswith(".BSFC_charged") and isinstance(row[k], (int, float)):
                m = k.rsplit(".", 1)[0]
                out[f"{m}.fuel_benefit"] = 1.0 - row[k] / b
                units[f"{m}.fuel_benefit"] = "1"
    return out


