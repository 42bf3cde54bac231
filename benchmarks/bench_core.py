"""Speed of the acausal core, measured in one run (ratios are meaningful, absolute times
depend on the machine).

    python benchmarks/bench_core.py

Prints, for each example and a generated chain of 200 components: the time of the compile
pipeline (flatten + sort + solve), the function build time, the simulation wall time and
real-time factor (wall / simulated time) without and with the compiled path, and the C
compile time without and with the cache.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import cdasys

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ["two_inertias", "orifice_discharge", "gear_train", "shaft_line"]


def chain_netlist(n_inertias: int) -> str:
    lines = ["components:", "  drive: {type: Sine, params: {amplitude: 10 N*m, f: 5 Hz}}",
             "  motor: {type: Torque}"]
    for i in range(n_inertias):
        lines.append(f"  J{i}: {{type: Inertia, params: {{J: {0.01 * (1 + i % 3)} kg*m^2}}}}")
        if i < n_inertias - 1:
            lines.append(f"  k{i}: {{type: SpringDamper, params: {{c: 2000 N*m/rad, "
                         f"d: 0.5 N*m*s/rad}}}}")
    lines += ["connections:", "  - [drive.y, motor.tau]", "  - [motor.flange, J0.flange_a]"]
    for i in range(n_inertias - 1):
        lines.append(f"  - [J{i}.flange_b, k{i}.flange_a]")
        lines.append(f"  - [k{i}.flange_b, J{i + 1}.flange_a]")
    lines.append("experiment: {stop_time: 1 s, output_interval: 1 ms}")
    return "\n".join(lines) + "\n"


def measure(path: Path, label: str) -> None:
    t0 = time.perf_counter()
    m = cdasys.load(path)
    t_load = time.perf_counter() - t0
    comp = m.compile()
    t_pipe = sum(comp.timings.values())
    counts = comp.counts()
    rows = []
    for compiled in (False, True):
        sim = m.simulator(compiled=compiled, progress=False)
        t0 = time.perf_counter()
        res = sim.run()
        wall = time.perf_counter() - t0
        span = res.time[-1] - res.time[0]
        rows.append((compiled, sim.build_time, sim.compile_time, sim.cached, wall, wall / span))
    print(f"{label:24s} {counts['components']:5d} comp {counts['equations']:6d} eq "
          f"{counts['states']:4d} states | load {1e3 * t_load:7.1f} ms  pipeline "
          f"{1e3 * t_pipe:7.1f} ms")
    for compiled, tb, tc, cached, wall, rtf in rows:
        how = "compiled" if compiled else "casadi VM"
        extra = f", C compile {tc:5.2f} s ({'cached' if cached else 'fresh'})" if compiled \
            else ""
        print(f"    {how:9s}: build {1e3 * tb:6.1f} ms, simulate {wall:7.3f} s, "
              f"real-time factor {rtf:8.4f}{extra}")


def main() -> int:
    cache = Path(tempfile.mkdtemp(prefix="cdasys-bench-cache-"))
    os.environ["CDASYS_CACHE"] = str(cache)
    print(f"cdasys core benchmark (python {sys.version.split()[0]}, cache {cache})")
    for ex in EXAMPLES:
        measure(ROOT / "models/examples" / f"{ex}.yaml", ex)
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "chain200.yaml"
        f.write_text(chain_netlist(100))   # 100 inertias + 99 springs + 2 sources
        measure(f, "generated chain (201)")
        # compile time with and without the cache: a second load of the same model
        m = cdasys.load(f)
        for attempt in ("again (cache)",):
            sim = m.simulator(compiled=True, progress=False)
            print(f"    C compile {attempt}: {sim.compile_time:.3f} s, cached={sim.cached}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
