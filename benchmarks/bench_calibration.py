"""Speed of the calibration's model, in one run: build time of one operating point's
closed cycle, wall time of a run for new multipliers, of a run with the forward
sensitivities (the Jacobian of the trace), and of the mean over the cycle-to-cycle
cubature (4 runs); the ratios are what matters (absolute times depend on the machine).

    python benchmarks/bench_calibration.py [--repeat 20]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from cdasys.systems.studies.closed_cycle import ClosedCycle, ClosedCycleSpec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=20)
    a = ap.parse_args()
    # 1000 rpm, 2 bar, four cylinders: the state at IVC of models/normal.yaml
    spec = ClosedCycleSpec(name="n1000_b2", bore=0.072, stroke=0.097, rod=0.1522, cr=12.0,
                           speed=1000 * math.pi / 30, spark=math.radians(17.5),
                           ivc=math.radians(-150.0), evo=math.radians(140.0),
                           p_ivc=0.345e5, trapped_mass=138.75e-6, fuel_fraction=0.0562,
                           burned_fraction=0.098)
    t0 = time.perf_counter()
    cc = ClosedCycle(spec)
    t_build = time.perf_counter() - t0
    C = np.array([1.15, 1.5, 0.85, 1.3])
    cc.trace_and_jacobian(C)      # first call builds the sensitivity integrator

    def timed(f, n: int) -> float:
        t = time.perf_counter()
        for k in range(n):
            f(C * (1 + 1e-3 * k))
        return (time.perf_counter() - t) / n

    t_run = timed(cc.trace, a.repeat)
    t_sens = timed(cc.trace_and_jacobian, max(a.repeat // 4, 2))
    t_mean = timed(lambda c: cc.mean_trace(c, 0.03), max(a.repeat // 4, 2))
    n = len(cc.theta_post)
    print(f"closed cycle of one point: {len(cc.sim.dae.x)} states, spark to EVO {n} "
          f"samples of 0.5 deg")
    print(f"  build (netlist, compile pipeline, IVC to spark)  {t_build * 1e3:8.1f} ms")
    print(f"  run for new multipliers (spark to EVO)           {t_run * 1e3:8.2f} ms")
    print(f"  run with forward sensitivities (4 multipliers)   {t_sens * 1e3:8.2f} ms"
          f"  ({t_sens / t_run:.0f} x a run)")
    print(f"  mean over the cycle-to-cycle cubature (4 runs)   {t_mean * 1e3:8.2f} ms"
          f"  ({t_mean / t_run:.1f} x a run)")
    print(f"  runs per second on one core                      {1 / t_run:8.0f}")


if __name__ == "__main__":
    main()
