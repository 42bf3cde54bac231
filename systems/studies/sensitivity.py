"""The sensitivity study of the MHSG control result: the study of `cdasys run
models/cda.yaml` (every controller, the bound) at each end of each assumption's range,
one at a time, and over the corners of a joint box, with a tornado plot and the
assumption sets that reach a target reduction (docs/mhsg.md, "Sensitivity").

A netlist asks for it with a study section of type sensitivity (the netlist is the
baseline; `extends:` the engine it studies)::

    study:
      type: sensitivity
      controller: mhsg_ctrl
      methods: [none, paper, limit_aware]
      target: 0.98                     # TD reduction asked (the paper's 98 %)
      assumptions:
        twv_leak:
          description: leak area of the closed branch of the three-way valve
          source: why this range (a citation, or what it rests on)
          low:  {three_way.A_leak: 0.5 mm^2}     # overrides at the low end
          high: {three_way.A_leak: 8 mm^2}       # and at the high end
        ...
      joint: [imv_leak, twv_leak, friction]      # the 2^k corners of their box

Every point (the baseline, each end, each corner) is a full MHSG study under
`points/<key>/`, run on local processes (the sweep's pool: a killed worker costs its
point only); its row is kept in `points/<key>.json` and a second run computes only the
points missing or whose settings changed. summary.json:

    baseline            the row of the baseline (`<method>.<index>`, `bound.<index>`,
                        `engine.<figure>`)
    assumptions         per assumption: description, source, low / high (the overrides),
                        at_low / at_high (the rows' figures of interest, FIGURES),
                        swing (high - low, of each figure)
    ranking             the assumptions by |swing| of the limit-aware TD reduction
    joint               the corners (their ends and figures), the best corner per
                        controller, `best_case` (every assumption at the end that raises
                        the limit-aware TD reduction, one more point; study: best_case:
                        false leaves it out) and the points whose TD reduction reaches
                        `target` for a controller or the bound (`reaching_target`)
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import re
from pathlib import Path
from typing import Any

from ..netlist import At
from ..yamlio import LDict, NetlistError

log = logging.getLogger("cdasys")

#: the figures of each point that the assumptions' entries carry (row keys)
FIGURES = [f"{m}.{k}" for m in ("paper", "limit_aware")
           for k in ("torque_deviation_reduction", "peak_to_peak_reduction",
                     "mhsg_average_power", "BSFC_charged")] + \
    ["bound.torque_deviation_reduction", "bound.peak_to_peak_bound_reduction",
     "bound.mhsg_average_power", "bound.lag_torque_deviation_reduction",
     "none.torque_deviation", "none.BSFC", "engine.BSFC"]
ENDS = ("low", "high")


def _where(d: Any, k: str, fallback: str) -> str:
    """file:line of entry k (merged entries keep their file: overlay.where_of)."""
    from ..overlay import where_of
    w = where_of(d, k) if isinstance(d, LDict) else "?"
    return fallback if w.startswith("?") else w


def parse_spec(model: Any, path: str | Path) -> dict[str, Any]:
    """The sensitivity section of `model` (loaded from `path`), checked: every
    assumption with a low and a high mapping of overrides, the joint names known."""
    spec = model.doc.get("study") or {}
    where = _where(model.doc, "study", f"{path}:1")
    ass = spec.get("assumptions")
    if not isinstance(ass, dict) or not ass:
        raise NetlistError("the sensitivity study has no assumptions", where,
                           "add study: assumptions: {name: {low: {...}, high: {...}}}")
    out: dict[str, Any] = {}
    for name, a in ass.items():
        w = _where(ass, name, where)
        if not re.fullmatch(r"[A-Za-z0-9_]+", str(name)):
            raise NetlistError(f"assumption name '{str(name)[:40]}' is not a plain name", w,
                               "use letters, digits and _ (it names the point's folder)")
        if not isinstance(a, dict):
            raise NetlistError(f"assumption {name} is not a mapping", w,
                               "give description, source, low: {...} and high: {...}")
        ends = {}
        for e in ENDS:
            v = a.get(e)
            if not isinstance(v, dict) or not v:
                raise NetlistError(f"assumption {name} has no {e}: overrides", w,
                                   f"write {e}: {{component.parameter: value with unit}}")
            ends[e] = {str(k): At(val, _where(v, k, w)) for k, val in v.items()}
        if set(ends["low"]) != set(ends["high"]):
            raise NetlistError(f"assumption {name}: low and high set different parameters",
                               w, "set the same parameters at both ends")
        out[str(name)] = {"description": str(a.get("description", "")),
                          "source": str(a.get("source", "")), **ends}
    joint = spec.get("joint") or []
    if not isinstance(joint, list) or any(j not in out for j in joint):
        bad = [j for j in joint if j not in out] if isinstance(joint, list) else [joint]
        raise NetlistError(f"study.joint names unknown assumptions: {bad}",
                           _where(spec, "joint", where),
                           f"list some of {', '.join(out)}")
    if len(joint) > 6:
        raise NetlistError(f"study.joint has {len(joint)} assumptions: 2^{len(joint)} "
                           "corners", _where(spec, "joint", where), "list at most 6")
    methods = spec.get("methods", ["none", "paper", "limit_aware"])
    if not isinstance(methods, list) or not all(isinstance(m, str) for m in methods):
        raise NetlistError("study.methods must be a list of controller methods",
                           _where(spec, "methods", where), "e.g. [none, paper, limit_aware]")
    target = spec.get("target", 0.98)
    if isinstance(target, bool) or not isinstance(target, (int, float)) or \
            not 0 < target <= 1:
        raise NetlistError(f"study.target must be a TD reduction in (0, 1], not "
                           f"{str(target)[:40]!r}", _where(spec, "target", where),
                           "e.g. target: 0.98")
    return {"assumptions": out, "joint": [str(j) for j in joint], "methods": methods,
            "target": float(target), "best_case": bool(spec.get("best_case", True))}


def overrides_of(spec: dict[str, Any], ends: dict[str, str]) -> dict[str, Any]:
    """The overrides of a point: each assumption of `ends` at its end (low or high)."""
    ov: dict[str, Any] = {}
    for n, e in ends.items():
        ov.update(spec["assumptions"][n][e])
    return ov


def points(spec: dict[str, Any]) -> list[tuple[str, dict[str, Any], dict[str, str]]]:
    """(key, overrides, ends) of every point: the baseline, each assumption's ends, the
    corners of the joint box."""
    ends_of = [("baseline", {})] + [(f"{n}-{e}", {n: e}) for n in spec["assumptions"]
                                    for e in ENDS]
    if spec["joint"]:
        for combo in itertools.product(ENDS, repeat=len(spec["joint"])):
            ends = dict(zip(spec["joint"], combo))
            ends_of.append(("joint-" + "-".join(f"{n}_{e}" for n, e in ends.items()),
                            ends))
    return [(k, overrides_of(spec, ends), ends) for k, ends in ends_of]


def _settings(common: str, ov: dict[str, Any]) -> str:
    """What a point's result depends on: `common` (the hash of the netlist after
    extends, the methods and cdasys's code: `_common_settings`) and its overrides."""
    h = hashlib.sha256(common.encode())
    h.update(json.dumps({k: str(v.value if isinstance(v, At) else v) for k, v in ov.items()},
                        sort_keys=True).encode())
    return h.hexdigest()[:16]


def _common_settings(model: Any, methods: list[str]) -> str:
    """The part of every point's settings that the points share, computed once (the
    code hash reads every source file)."""
    from .sweep import code_hash
    h = hashlib.sha256()
    h.update(json.dumps(model.doc, sort_keys=True, default=str).encode())
    h.update(json.dumps(methods).encode())
    h.update(code_hash().encode())
    return h.hexdigest()


def _label(ov: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v.value if isinstance(v, At) else v}" for k, v in ov.items())


RANKED = ("limit_aware.torque_deviation_reduction", "paper.torque_deviation_reduction",
          "bound.torque_deviation_reduction")


def best_ends(spec: dict[str, Any], rows: dict[str, dict[str, Any]]) -> dict[str, str]:
    """Each assumption's end with the higher TD reduction (of the first of RANKED that
    both ends have; assumptions that move it by less than 0.1 point stay at baseline)."""
    out = {}
    for n in spec["assumptions"]:
        lo, hi = _figs(rows.get(f"{n}-low", {})), _figs(rows.get(f"{n}-high", {}))
        f = next((f for f in RANKED if f in lo and f in hi), None)
        if f is not None and abs(hi[f] - lo[f]) >= 1e-3:
            out[n] = "high" if hi[f] > lo[f] else "low"
    return out


def run_sensitivity(path: str | Path, out: Path, overrides: dict[str, Any] | None = None,
                    jobs: int | None = None, progress: bool = True) -> dict[str, Any]:
    """Run every point still missing (in parallel), write summary.json and the tornado
    plots. Returns the summary (with `report_text`)."""
    from cdasys.solver.cores import available_cores
    from cdasys.solver.store import atomic_path

    from ..model import load
    from .sweep import Progress, _run_local, _write_json
    out = Path(out)
    (out / "points").mkdir(parents=True, exist_ok=True)
    base = load(path, overrides)
    spec = parse_spec(base, path)
    pts = points(spec)
    common = dict(overrides or {})
    # every end's overrides load (names, units) before anything runs
    for e in ENDS:
        load(path, {**common, **overrides_of(spec, dict.fromkeys(spec["assumptions"], e))})
    shared = _common_settings(base, spec["methods"])
    keys = {k: _settings(shared, {**common, **ov}) for k, ov, _ in pts}

    def read(k: str) -> dict[str, Any]:
        try:
            return json.loads((out / "points" / f"{k}.json").read_text())
        except (OSError, ValueError):
            return {}

    def missing(i: int) -> bool:
        old = read(pts[i][0])
        return not (old.get("ok") and old.get("settings") == keys[pts[i][0]])
    todo = [i for i in range(len(pts)) if missing(i)]
    n = min(int(jobs) if jobs else available_cores(), max(len(todo), 1))
    print(f"  {len(pts)} points ({len(spec['assumptions'])} assumptions x 2 ends, "
          f"{len(pts) - 1 - 2 * len(spec['assumptions'])} joint corners, the baseline), "
          f"{len(pts) - len(todo)} done before, {len(todo)} to run on {n} local processes",
          flush=True)
    prog = Progress(len(pts), len(pts) - len(todo), progress)

    def args(i: int) -> tuple[str, dict[str, Any], str]:
        k, ov, _ = pts[i]
        return (str(path), {**common, **ov, "__methods__": spec["methods"]},
                str(out / "points" / k))

    def finished(i: int, res: dict[str, Any]) -> None:
        k, ov, ends = pts[i]
        _write_json(out / "points" / f"{k}.json",
                    {"key": k, "ends": ends, "overrides": _label(ov),
                     "settings": keys[k], **res})
        prog.tick(bool(res.get("ok")))
        if not res.get("ok"):
            log.warning("sensitivity: point %s failed: %s", k, res.get("error"))
    best_alias: str | None = None
    interrupted = False
    try:
        if todo:
            _run_local(n, todo, args, finished)
        if spec["best_case"]:
            # every assumption at the end that raises the ranking figure, together
            ends = best_ends(spec, {k: read(k) for k, _, _ in pts})
            same = next((k for k, _, e in pts if e == ends), None)
            if same is not None:            # an end or a corner already is the best case
                best_alias = same
            else:
                ov = overrides_of(spec, ends)
                pts.append(("best_case", ov, ends))
                keys["best_case"] = _settings(shared, {**common, **ov})
                prog.total += 1
                if missing(len(pts) - 1):
                    _run_local(1, [len(pts) - 1], args, finished)
    except KeyboardInterrupt:
        interrupted = True          # the finished points are kept; a second run resumes
    finally:
        prog.close()
    rows = {k: read(k) for k, _, _ in pts}
    if best_alias is not None:
        pts.append(("best_case", {}, next(e for k, _, e in pts if k == best_alias)))
        rows["best_case"] = rows[best_alias]
    summary = summarise(spec, pts, rows, str(path))
    if interrupted:
        summary["status"] = "interrupted"
    from .sensitivity_plots import tornado_plots
    summary["plots"] = tornado_plots(summary, out)
    summary["files"] = summary["plots"] + ["summary.json"]
    text = sensitivity_table(summary)
    summary["table"] = text.splitlines()
    with atomic_path(out / "summary.json") as tmp:
        from cdasys.solver.results import _jsonable
        tmp.write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    summary["report_text"] = text
    return summary


def _figs(row: dict[str, Any]) -> dict[str, float]:
    r = row.get("row") or {}
    return {f: r[f] for f in FIGURES if isinstance(r.get(f), (int, float))}


def summarise(spec: dict[str, Any], pts: list[tuple[str, dict[str, Any], dict[str, str]]],
              rows: dict[str, dict[str, Any]], model: str) -> dict[str, Any]:
    """summary.json of the study from the points' rows (module docstring)."""
    failed = [k for k, _, _ in pts if not rows.get(k, {}).get("ok")]
    base = _figs(rows.get("baseline", {}))
    ass: dict[str, Any] = {}
    for n, a in spec["assumptions"].items():
        lo, hi = _figs(rows.get(f"{n}-low", {})), _figs(rows.get(f"{n}-high", {}))
        ass[n] = {"description": a["description"], "source": a["source"],
                  "low": _label(a["low"]), "high": _label(a["high"]),
                  "at_low": lo, "at_high": hi,
                  "swing": {f: hi[f] - lo[f] for f in FIGURES if f in lo and f in hi}}
    # by the swing of the limit-aware TD reduction, else the paper controller's
    ranking = sorted(ass, key=lambda n: -abs(next(
        (ass[n]["swing"][f] for f in RANKED[:2] if f in ass[n]["swing"]), 0.0)))
    corners = [{"ends": e, "figures": _figs(rows.get(k, {}))}
               for k, _, e in pts if k.startswith("joint-")]
    target = spec["target"]
    joint: dict[str, Any] = {"assumptions": spec["joint"], "corners": corners}
    if corners:
        for m in ("paper", "limit_aware", "bound"):
            f = f"{m}.torque_deviation_reduction"
            have = [c for c in corners if f in c["figures"]]
            if have:
                best = max(have, key=lambda c: c["figures"][f])
                joint.setdefault("best", {})[m] = {"ends": best["ends"],
                                                   "torque_deviation_reduction":
                                                   best["figures"][f]}
    reach = []
    for k, _, e in pts:
        f = _figs(rows.get(k, {}))
        for m in ("paper", "limit_aware", "bound"):
            v = f.get(f"{m}.torque_deviation_reduction")
            if v is not None and v >= target:
                reach.append({"point": k, "ends": e, "by": m, "value": v})
    joint["reaching_target"] = reach
    bc = next(((k, e) for k, _, e in pts if k == "best_case"), None)
    if bc is not None:
        joint["best_case"] = {"ends": bc[1], "figures": _figs(rows.get("best_case", {}))}
    return {"status": "completed" if not failed else "incomplete",
            "model": model, "methods": spec["methods"], "target": target,
            "failed_points": failed, "baseline": base, "assumptions": ass,
            "ranking": ranking, "joint": joint,
            "definitions": "figures per point: <method>.<index> of the MHSG study at that "
                           "point (reductions as fractions, powers in kW, BSFC in g/kWh; "
                           "BSFC_charged: the MHSG's net electric energy charged at the "
                           "study's generation efficiency); bound: the zero-lag optimum "
                           "under the limits (components/mhsg/bound.py); swing = at_high "
                           "- at_low"}


def sensitivity_table(s: dict[str, Any]) -> str:
    """The study's table: per assumption (in the ranking's order) the TD reduction of
    each controller and the bound at the low and high end."""
    b = s["baseline"]
    cols = [("paper", "paper"), ("limit_aware", "limit-aware"), ("bound", "bound")]

    def pct(d: dict[str, float], m: str) -> str:
        v = d.get(f"{m}.torque_deviation_reduction")
        return f"{100 * v:5.1f}" if v is not None else "    -"
    head = f"  {'assumption':16s} " + " ".join(f"{lab + ' TD red. lo/hi [%]':>30s}"
                                               for _, lab in cols)
    lines = ["  TD reduction at the low / high end of each assumption (baseline: " +
             ", ".join(f"{lab} {pct(b, m).strip()} %" for m, lab in cols) + ")", head]
    for n in s["ranking"]:
        a = s["assumptions"][n]
        lines.append(f"  {n:16s} " + " ".join(
            f"{pct(a['at_low'], m) + ' / ' + pct(a['at_high'], m):>30s}" for m, _ in cols))
    j = s["joint"]
    if j.get("best"):
        for m, bst in j["best"].items():
            ends = ", ".join(f"{k} {v}" for k, v in bst["ends"].items())
            lines.append(f"  best corner of the joint box for {m}: "
                         f"{100 * bst['torque_deviation_reduction']:.1f} % ({ends})")
    if j.get("best_case"):
        f = j["best_case"]["figures"]
        lines.append("  best case (every assumption at its better end): " + ", ".join(
            f"{lab} {pct(f, m).strip()} %" for m, lab in cols))
    reach = [r for r in j.get("reaching_target", []) if r["by"] != "bound"]
    lines.append(f"  points where a controller reaches {100 * s['target']:.0f} %: " +
                 (", ".join(f"{r['point']} ({r['by']} {100 * r['value']:.1f} %)"
                            for r in reach) or "none"))
    if s["failed_points"]:
        lines.append(f"  failed points: {', '.join(s['failed_points'])}")
    return "\n".join(lines)


__all__ = ["FIGURES", "overrides_of", "parse_spec", "points", "run_sensitivity",
           "sensitivity_table", "summarise"]
