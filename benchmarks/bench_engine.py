"""Speed of the engine models, in one run: states, C compile time (fresh and cached),
wall time per engine cycle and real-time factor (wall / simulated time) of the compiled
path, for models/normal.yaml, models/cda.yaml without the MHSG controller, and the
closed loop of models/cda.yaml with each controller (the paper's and the limit-aware
one); the wall time split into integration, outputs on the 0.5 deg grid and the
sampled blocks (the controllers).

    python benchmarks/bench_engine.py [--cycles 10]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import cdasys

ROOT = Path(__file__).resolve().parent.parent


def bench(path: Path, cycles: int, extra: dict | None = None, label: str = "") -> None:
    ov = {"experiment.cycles": cycles, "ecu.stop_when_converged": False, **(extra or {})}
    t0 = time.perf_counter()
    m = cdasys.load(path, ov)
    comp = m.compile()
    t_pipe = time.perf_counter() - t0
    sim = m.simulator(progress=False, compiled=True)
    fresh = sim.compile_time
    sim2 = cdasys.load(path, ov).simulator(progress=False, compiled=True)
    cached = sim2.compile_time
    t0 = time.perf_counter()
    res = sim2.run()
    wall = time.perf_counter() - t0
    sim_t = float(res.time[-1] - res.time[0])
    c = comp.counts()
    print(f"{path.name}{label}: {c['components']} components, {c['equations']} equations, "
          f"{c['states']} states ({len(sim2.dyn)} in the Newton system, "
          f"{len(sim2.quad)} quadratures)")
    print(f"  load + compile pipeline {t_pipe:.2f} s; C compile {fresh:.1f} s fresh, "
          f"{cached * 1e3:.1f} ms cached")
    print(f"  {cycles} cycles ({sim_t:.3f} s of engine time) in {wall:.2f} s: "
          f"{wall / cycles * 1e3:.0f} ms per cycle, real-time factor {wall / sim_t:.3f} "
          f"({sim_t / wall:.2f}x real time)")
    print("  of which " + ", ".join(f"{k} {v:.2f} s" for k, v in sim2.split.items()))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=10)
    args = ap.parse_args()
    os.environ.setdefault("CDASYS_CACHE", tempfile.mkdtemp(prefix="cdasys-bench-"))
    models = ROOT / "models"
    bench(models / "normal.yaml", args.cycles)
    bench(models / "cda.yaml", args.cycles, label=" (no MHSG torque)")
    for meth in ("paper", "limit_aware"):
        bench(models / "cda.yaml", args.cycles, {"mhsg_ctrl.method": meth},
              f" (closed loop, {meth} controller)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
