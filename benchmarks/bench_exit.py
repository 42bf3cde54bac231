"""The main job's time from the end of integration to exit, and its wall time.

    python benchmarks/bench_exit.py [--jobs N] [--out DIR] [-- EXTRA CDASYS RUN ARGS]

Runs `cdasys run models/cda.yaml` in a child process. A `sitecustomize` hook (in a
temporary folder on PYTHONPATH, so it is active in the study's worker processes too)
records the wall-clock time when each `Simulator.run` returns; the child's output lines
are stamped as they arrive. Printed: the end of each integration, the process's exit,
the time from the end of the last integration to exit, the total wall time, the CPU
time of the job's processes, and the machine's load average (other work on the machine
shows in the wall times, not in the CPU time).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

HOOK = '''
import os, time
if os.environ.get("CDASYS_TIMING_LOG"):
    import importlib
    _s = importlib.import_module("cdasys.solver.simulate")
    _run = _s.Simulator.run
    def run(self, *a, **k):
        try:
            return _run(self, *a, **k)
        finally:
            with open(os.environ["CDASYS_TIMING_LOG"], "a") as fh:
                fh.write(f"{os.getpid()} {time.time():.6f}\\n")
    _s.Simulator.run = run
'''


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--out", default=None)
    ap.add_argument("--model", default="models/cda.yaml")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    ap.add_argument("extra", nargs="*")
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="cdasys-bench-exit-"))
    (tmp / "sitecustomize.py").write_text(HOOK)
    log = tmp / "timing.log"
    out = Path(a.out) if a.out else tmp / "run"
    env = dict(os.environ, CDASYS_TIMING_LOG=str(log),
               PYTHONPATH=os.pathsep.join([str(tmp), os.environ.get("PYTHONPATH", "")]))
    cmd = [sys.executable, "-m", "cdasys.cli", "run", a.model, "--out", str(out),
           *(["--jobs", str(a.jobs)] if a.jobs is not None else []), *a.extra]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    load0 = os.getloadavg()[0]
    t0 = time.time()
    p = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, bufsize=1)

    def pump(stream, tag):
        for line in stream:
            print(f"{time.time() - t0:8.2f} {tag} {line}", end="", flush=True)
    th = [threading.Thread(target=pump, args=(s, t)) for s, t in
          ((p.stdout, "out"), (p.stderr, "err"))]
    for t in th:
        t.start()
    rc = p.wait()
    t_exit = time.time()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    for t in th:
        t.join()
    ends = sorted(float(x.split()[1]) for x in log.read_text().split("\n") if x.strip()) \
        if log.exists() else []
    res = {"command": " ".join(cmd[2:]), "returncode": rc, "wall": t_exit - t0,
           "integration_ends": [e - t0 for e in ends],
           "end_of_integration_to_exit": (t_exit - ends[-1]) if ends else None,
           # CPU time of the job's processes (those waited for: the workers, the plot
           # processes), and the load average of the machine at the start and the end
           "cpu": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
           "load_average": [load0, os.getloadavg()[0]],
           "out": str(out)}
    print(json.dumps(res, indent=2))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=2) + "\n")
    return rc


if __name__ == "__main__":
    sys.exit(main())
