"""Sweep throughput, in one run: points per minute of a small CDA sweep (2 speeds x
2 BMEPs, the engine without the MHSG controller, a fixed number of cycles) on 1 and 2
local processes, and the speed-up.

    python benchmarks/bench_sweep.py [--cycles 12]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from cdasys.systems.studies.sweep import load_sweep, run_sweep

ROOT = Path(__file__).resolve().parent.parent

SWEEP = """
description: throughput benchmark
model: {model}
grid:
  speed: "[1000, 2000] rpm"
  bmep: "[2, 3] bar"
methods: [none]
set: {{experiment.cycles: {cycles}, ecu.stop_when_converged: false}}
"""


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=12)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="cdasys-bench-sweep-"))
    os.environ.setdefault("CDASYS_CACHE", str(tmp / "cache"))
    f = tmp / "bench.yaml"
    f.write_text(SWEEP.format(model=ROOT / "models" / "cda.yaml", cycles=a.cycles))
    sw = load_sweep(f)
    # compile once outside the timing (every point then loads the cached library)
    import cdasys
    cdasys.load(ROOT / "models" / "cda.yaml").simulator(progress=False, compiled=True)
    rates = {}
    for jobs in (1, 2):
        t0 = time.perf_counter()
        r = run_sweep(sw, tmp / f"jobs{jobs}", jobs=jobs, progress=False,
                      log=lambda _s: None)
        el = time.perf_counter() - t0
        rates[jobs] = r["computed"] / el * 60
        print(f"{jobs} process{'es' if jobs > 1 else ''}: {r['computed']} points in "
              f"{el:.1f} s, {rates[jobs]:.2f} points per minute"
              + (f", {len(r['failed'])} failed" if r["failed"] else ""))
    print(f"speed-up with 2 processes: {rates[2] / rates[1]:.2f}x "
          f"({os.cpu_count()} CPUs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
