"""The general MHSG target on recorded traces of the three engines (issue 12, acceptance
2): the paper's inline-4 in CDA, the inline-3 with one cylinder off and the inline-6 with
a bank of three off (tests/data/*_trace.npz: the last cycle of `cdasys run` without MHSG,
cylinder pressures, crank speed and time on the 0.5 deg grid: of models/variants/i3.yaml
and i6.yaml converged, of models/cda.yaml the 6th cycle of `--single --set
experiment.cycles=6`, still settling). The engine torque is the controller's own
estimate from the pressures (Eqs. 9-13), its firing TDCs the model's engine data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cdasys
from cdasys.components.mhsg.indices import torque_deviation

ROOT = Path(__file__).parent.parent
CASES = [("i4_cda", "models/cda.yaml"), ("i3", "models/variants/i3.yaml"),
         ("i6", "models/variants/i6.yaml")]


def _engine_torque(name: str, model: str):
    d = np.load(ROOT / "tests" / "data" / f"{name}_trace.npz")
    ctrl = cdasys.load(ROOT / model).components["mhsg_ctrl"]
    theta = np.radians(d["angle_deg"])
    T = ctrl.engine_torque(theta, d["p"].astype(float), d["w"], d["t"])["engine"]
    return ctrl, T


@pytest.mark.parametrize("name, model", CASES, ids=[c[0] for c in CASES])
def test_ideal_profile_on_a_recorded_trace(name, model):
    """Engine torque + ratio x the general target (no limits, no lag): TD below 1e-9 of
    the engine's own (shift by the engine's firing interval), and the total is the mean
    of the engine torque over its n firing-interval shifts (computed here by rolls)."""
    ctrl, T = _engine_torque(name, model)
    n = ctrl.cylinders
    td0 = torque_deviation(T, n)
    assert td0 > 1.0                      # N*m: a trace with a real deviation
    total = T + ctrl.param["ratio"] * ctrl.general_target(T)
    assert torque_deviation(total, n) <= 1e-9 * td0
    k = len(T) // n
    mean = np.mean([np.roll(T, j * k) for j in range(n)], axis=0)
    assert np.max(np.abs(total - mean)) <= 1e-9 * np.ptp(T)


def test_paper_and_general_target_on_the_real_four_cylinder_trace():
    """On the recorded CDA trace (not exactly 360 deg periodic: cylinders 2 and 3 burn a
    little differently and the two gas springs differ), Eq. 14 and the general target
    differ by a little; Eq. 14 leaves a TD the general target does not."""
    ctrl, T = _engine_torque("i4_cda", "models/cda.yaml")
    g, p = ctrl.general_target(T), ctrl.paper_target(T)
    diff = float(np.sqrt(np.mean((g - p) ** 2)) / np.sqrt(np.mean(g ** 2)))
    r = ctrl.param["ratio"]
    td_paper = torque_deviation(T + r * p, 4)
    print(f"\nrecorded i4 CDA trace: RMS(general - paper) / RMS(general) = {diff:.3%}; "
          f"TD with the ideal Eq. 14 {td_paper:.3f} N*m of {torque_deviation(T, 4):.2f}")
    assert 0 < diff < 0.2
    assert td_paper > 1e3 * torque_deviation(T + r * g, 4)
