"""The sensitivity study (systems/studies/sensitivity.py, issue 16): one command, summary.json
with its `assumptions`, the tornado plots, a second run that reuses the points, the sign
of the leak's effect, and bad study sections as one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SMALL = f"""
extends: {ROOT / 'models/cda.yaml'}
study:
  type: sensitivity
  methods: [none, paper]
  target: 0.98
  assumptions:
    twv_leak:
      description: leak of the three-way valve's closed branch
      source: the range of models/studies/sensitivity.yaml
      low: {{three_way.A_leak: 0.5 mm^2}}
      high: {{three_way.A_leak: 8 mm^2}}
  joint: []
"""


@pytest.mark.xdist_group("engine_runs")
def test_sensitivity_study_of_the_three_way_leak(tmp_path, cli):
    """One assumption, the paper's controller: every point a full MHSG study; at the
    high leak the loop holds more charge (its pressure goes towards the exhaust's) and
    the torque pulse of the deactivated cylinders' gas spring fills the gaps between
    the firing pulses: the TD reduction reachable (the bound) and the paper
    controller's rise with the leak (issue 16: 90.3 % against 83.5 % at 8 mm^2)."""
    f = tmp_path / "sens.yaml"
    f.write_text(SMALL)
    out = tmp_path / "out"
    p = cli("run", str(f), "--out", str(out), "--no-progress")
    assert p.returncode == 0, p.stderr[-3000:]
    s = json.loads((out / "summary.json").read_text())
    a = s["assumptions"]["twv_leak"]
    assert a["low"] == "three_way.A_leak = 0.5 mm^2" and a["source"]
    lo, hi = a["at_low"], a["at_high"]
    for k in ("paper.torque_deviation_reduction", "bound.torque_deviation_reduction"):
        assert hi[k] > lo[k]
        assert a["swing"][k] == pytest.approx(hi[k] - lo[k])
    # the baseline (2 mm^2) lies between the ends
    b = s["baseline"]["bound.torque_deviation_reduction"]
    assert lo["bound.torque_deviation_reduction"] < b < hi["bound.torque_deviation_reduction"]
    assert s["ranking"] == ["twv_leak"] and s["failed_points"] == []
    assert (out / "tornado_torque_deviation.png").stat().st_size > 10000
    assert "twv_leak" in p.stdout and "TD reduction" in p.stdout
    # a second run computes nothing: the points are reused
    p2 = cli("run", str(f), "--out", str(out), "--no-progress")
    assert p2.returncode == 0
    assert json.loads((out / "summary.json").read_text())["assumptions"] == \
        s["assumptions"]
    assert "3 done before, 0 to run" in p2.stdout


@pytest.mark.parametrize("edit, new, msg", [
    ("      high: {three_way.A_leak: 8 mm^2}\n", "", "has no high: overrides"),
    ("  joint: []\n", "  joint: [nothing]\n", "unknown assumptions"),
    ("  target: 0.98\n", "  target: 98 %\n", "study.target"),
    ("    twv_leak:\n", "    twv/leak:\n", "not a plain name"),
])
def test_bad_sensitivity_section_is_one_line(tmp_path, cli, edit, new, msg):
    assert edit in SMALL
    text = SMALL.replace(edit, new)
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    p = cli("run", str(f), "--out", str(tmp_path / "o"))
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and msg in p.stderr and "bad.yaml:" in p.stderr


def test_a_wrong_unit_in_an_assumption_names_the_line(tmp_path, cli):
    f = tmp_path / "unit.yaml"
    f.write_text(SMALL.replace("low: {three_way.A_leak: 0.5 mm^2}",
                               "low: {three_way.A_leak: 0.5 mm}"))
    p = cli("run", str(f), "--out", str(tmp_path / "o"))
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "unit.yaml:" in p.stderr and "A_leak" in p.stderr


def test_best_case_and_joint_summary_from_rows():
    """From the rows of the points: each assumption's better end (by the limit-aware TD
    reduction, an assumption that moves it by less than 0.1 point stays at baseline),
    the swing, the ranking by |swing|, the best corner and the points that reach the
    target."""
    from cdasys.systems.studies.sensitivity import best_ends, points, summarise
    spec = {"assumptions": {n: {"description": n, "source": "s", "low": {f"{n}.x": 1},
                                "high": {f"{n}.x": 2}} for n in ("a", "b", "c")},
            "joint": ["a", "b"], "methods": ["none", "limit_aware"], "target": 0.9,
            "best_case": True}
    la = "limit_aware.torque_deviation_reduction"

    def row(v: float) -> dict:
        return {"ok": True, "row": {la: v, "bound.torque_deviation_reduction": v + 0.05}}
    rows = {"baseline": row(0.70), "a-low": row(0.60), "a-high": row(0.80),
            "b-low": row(0.75), "b-high": row(0.72), "c-low": row(0.7002),
            "c-high": row(0.7001), "joint-a_low-b_low": row(0.65),
            "joint-a_low-b_high": row(0.62), "joint-a_high-b_low": row(0.88),
            "joint-a_high-b_high": row(0.83)}
    assert best_ends(spec, rows) == {"a": "high", "b": "low"}
    pts = points(spec)
    assert [k for k, _, _ in pts][:3] == ["baseline", "a-low", "a-high"] and len(pts) == 11
    s = summarise(spec, pts, rows, "m.yaml")
    assert s["ranking"] == ["a", "b", "c"]
    assert s["assumptions"]["a"]["swing"][la] == pytest.approx(0.20)
    assert s["joint"]["best"]["limit_aware"]["ends"] == {"a": "high", "b": "low"}
    reach = {(r["point"], r["by"]) for r in s["joint"]["reaching_target"]}
    assert reach == {("joint-a_high-b_low", "bound")}
    assert s["status"] == "completed" and s["failed_points"] == []
