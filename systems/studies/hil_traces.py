"""The pressure traces of a HIL-class model (models/lib/hil_base.yaml): each cylinder's
pressure over the last cycle of a run of the detailed engine, from its firing TDC, on
the grid of PressureTraceCylinder (n values over 720 deg), written as a netlist that
extends the HIL base::

    python -m cdasys.systems.studies.hil_traces models/cda.yaml models/lib/hil_traces_1000rpm.yaml \
        [--set speed=3000rpm ...]

The detailed run is the model as it is (its ECU brings it to its BMEP target and stops
at the steady state); the MHSG's torque is left as the model has it (method none in
models/cda.yaml: the traces are the engine's own).
"""

from __future__ import annotations

import argparse
import math
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

CYCLE = 4.0 * math.pi


def traces(model: str | Path, overrides: dict[str, Any] | None = None,
           n: int = 1440) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Run the detailed model; per cylinder unit (cyl1, cyl2, ...) its pressure [Pa] at
    k 720 deg / n from its firing TDC over the run's last cycle, and facts of the run."""
    import cdasys
    m = cdasys.load(model, overrides or {})
    r = m.simulate(progress=False)
    comp = m.components
    cyls = sorted((p[:-len(".cyl")] for p, c in comp.items()
                   if type(c).__name__ == "Cylinder" and p.endswith(".cyl")),
                  key=lambda s: int("".join(ch for ch in s if ch.isdigit()) or 0))
    if not cyls:
        raise ValueError(f"{model}: no cylinder units (cylN.cyl) to take traces from")
    ang = np.asarray(r.angle, dtype=float)
    out = cycle_traces(ang, {c: r[f"{c}.cyl.p"] for c in cyls},
                       {c: float(comp[f"{c}.cyl"].param["theta_tdc"]) for c in cyls}, n)
    start = ang[-1] - CYCLE
    facts = {"speed_rpm": float(np.mean(r["crank.w"][ang >= start])) * 30 / math.pi,
             "cycles": float((ang[-1] - ang[0]) / CYCLE), "cylinders": cyls}
    if "ecu.BMEP" in r.signals:
        facts["BMEP_bar"] = float(r["ecu.BMEP"][-1]) / 1e5
    return out, facts


def cycle_traces(angle: np.ndarray, p: dict[str, np.ndarray], tdc: dict[str, float],
                 n: int = 1440) -> dict[str, np.ndarray]:
    """Each cylinder's pressure over the last cycle of the run (`angle` [rad], absolute),
    at its local angles k 720 deg / n, k = 0..n-1, from its firing TDC `tdc` [rad]
    (linear interpolation of the run's output points)."""
    ang = np.asarray(angle, dtype=float)
    start = ang[-1] - CYCLE
    if start < ang[0] - 1e-9:
        raise ValueError("the run is shorter than one cycle")
    grid = np.arange(n) * CYCLE / n
    out: dict[str, np.ndarray] = {}
    for c, pc in p.items():
        # the absolute angle in the last cycle's window of each local angle
        phi = start + np.mod(grid + tdc[c] - start, CYCLE)
        out[c] = np.interp(phi, ang, np.asarray(pc, dtype=float))
    return out


def write(path: str | Path, tr: dict[str, np.ndarray], facts: dict[str, Any],
          source: str, base: str = "hil_base.yaml") -> None:
    """A netlist that extends `base` (relative to `path`'s folder) with the traces."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=False).stdout.strip() or "unknown"
    except OSError:
        commit = "unknown"
    speed = facts["speed_rpm"]
    lines = [
        "description: >",
        f"  Pressure traces of the detailed engine ({source}, commit {commit}) at "
        f"{speed:.0f} rpm" + (f", BMEP {facts['BMEP_bar']:.3f} bar" if "BMEP_bar" in facts
                              else "") + ",",
        f"  its last cycle after {facts['cycles']:.0f} cycles, from each cylinder's firing "
        "TDC; written by",
        "  python -m cdasys.systems.studies.hil_traces (do not edit by hand).",
        f"extends: {base}",
        "parameters:",
        f"  speed: {speed:.6g} rpm",
        "components:",
    ]
    for c, p in tr.items():
        vals = ", ".join(f"{v:.7g}" for v in p / 1e5)
        lines.append(f"  {c}:")
        lines.append(f"    params: {{p_trace: \"[{vals}] bar\"}}")
    Path(path).write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", help="the detailed engine netlist, e.g. models/cda.yaml")
    ap.add_argument("out", help="the netlist to write (next to hil_base.yaml)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--n", type=int, default=1440)
    a = ap.parse_args(argv)
    ov = dict(s.split("=", 1) for s in a.set)
    tr, facts = traces(a.model, ov, a.n)
    write(a.out, tr, facts, f"{a.model}" + "".join(f" --set {s}" for s in a.set))
    print(f"wrote {a.out}: {len(tr)} traces at {facts['speed_rpm']:.1f} rpm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
