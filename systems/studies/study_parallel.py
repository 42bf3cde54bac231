"""The controllers' runs of the MHSG study: one after the other in this process, or in
parallel in a local process pool (spawned processes, as the sweep's).

In parallel, each worker process runs one controller at a time (controllers first,
`none` last: its run is the shortest, so the runs end close together), writes its run
folder, and sends the study what it needs for its plots as soon as the run is
simulated, before writing the folder: the study draws its plots while the last run's
folder is being written. The messages and progress lines of a worker start with the
controller's name (`[paper] integration: ...`), each line written whole.

Ctrl-C: the runs being integrated stop and write what they computed (summary.json says
`interrupted`), runs not started do not start; a second Ctrl-C stops the workers at
once. The workers ignore SIGINT outside the integration (the study tells them when to
stop), so that an interrupt never leaves a half-written file.
"""

from __future__ import annotations

import io
import logging
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from cdasys.solver.cores import available_cores

from .study import ControllerRun, controller_run

log = logging.getLogger("cdasys")




def run_controllers(path: str | Path, overrides: dict[str, Any] | None, ctrl: str,
                    methods: list[str], out: Path, command: list[str] | None,
                    csv: str | None, mat: bool, settings: dict[str, Any],
                    jobs: int | None, arrived: Callable[[ControllerRun], None]
                    ) -> dict[str, ControllerRun]:
    """Run every controller method; `arrived(run)` as each is simulated. Returns the runs
    by method (after a failure, the sequential path stops: the later ones are missing).
    Raises SimulationInterrupted on Ctrl-C, after the runs have written their folders."""
    n = min(int(jobs) if jobs else available_cores(), len(methods))
    if n <= 1:
        def send(run: ControllerRun) -> None:
            arrived(run)
            _preload()      # matplotlib once, not in the plot processes of every run
        done: dict[str, ControllerRun] = {}
        for i, meth in enumerate(methods):
            log.info("study: controller %s (%d of %d)", meth, i + 1, len(methods))
            run = controller_run(path, overrides, ctrl, meth, out, command, csv, mat,
                                 send=send, settings=settings)
            done[meth] = run
            if run.error is not None:
                break
        return done
    return _in_processes(path, overrides, ctrl, methods, out, command, csv, mat,
                         settings, n, arrived)


def _in_processes(path: str | Path, overrides: dict[str, Any] | None, ctrl: str,
                  methods: list[str], out: Path, command: list[str] | None,
                  csv: str | None, mat: bool, settings: dict[str, Any], n: int,
                  arrived: Callable[[ControllerRun], None]) -> dict[str, ControllerRun]:
    from cdasys.solver.simulate import SimulationInterrupted

    from .parallel import stop_pool
    ctx = mp.get_context("spawn")
    # a SimpleQueue: a worker's put writes to the pipe itself, no feeder thread (a
    # worker forks its plot processes, which wants no other thread alive)
    q: Any = ctx.SimpleQueue()
    stop: Any = ctx.Event()
    order = [m for m in methods if m != "none"] + [m for m in methods if m == "none"]
    log.info("study: %d controllers (%s) on %d processes", len(methods),
             ", ".join(methods), n)
    # matplotlib (for the plot processes a worker forks): imported at the worker's start
    # when it has one run; else before the writing of its first run, so that its last
    # run's end does not wait for it
    pool = ProcessPoolExecutor(n, mp_context=ctx, initializer=_init_worker,
                               initargs=(q, stop, log.getEffectiveLevel(),
                                         n >= len(methods)))
    futs = {pool.submit(_task, str(path), overrides, ctrl, meth, out, command, csv, mat,
                        settings): meth for meth in order}
    done: dict[str, ControllerRun] = {}
    sent: set[str] = set()

    def take(block: float) -> None:
        """Read what the workers sent; else wait up to `block` s for a run to end."""
        if q.empty():
            pending = [f for f in futs if not f.done()]
            if pending and block:
                wait(pending, timeout=block, return_when=FIRST_COMPLETED)
        while not q.empty():
            run = q.get()
            sent.add(run.method)
            arrived(run)

    def collect() -> None:
        for f, meth in futs.items():
            if meth not in done and f.done() and not f.cancelled():
                run = f.result()           # an exception of the task is raised here
                done[meth] = run
                if run.error is not None:
                    stop.set()            # a failed run: the others not started stay so
                log.info("study: %s %s (%d of %d)", meth, "done" if run.error is None
                         else ("interrupted" if run.interrupted else "failed"),
                         len(done), len(methods))
    try:
        while len(done) < len(futs):
            take(0.05)
            collect()
        t0 = time.monotonic()          # what was sent and not read yet
        while {m for m, r in done.items() if r.error is None} - sent and \
                time.monotonic() - t0 < 5.0:
            take(0)
            time.sleep(0.02)
    except KeyboardInterrupt:
        stop.set()
        for f in futs:
            f.cancel()
        log.warning("study: interrupted; the runs write what they computed")
        try:
            while not all(f.done() for f in futs):
                _interrupt(pool)           # integrations stop; writing is not touched
                t0 = time.monotonic()
                while time.monotonic() - t0 < 2.0 and not all(f.done() for f in futs):
                    take(0.2)
            for f, meth in futs.items():
                if not f.cancelled() and f.exception() is None:
                    done[meth] = f.result()
        except KeyboardInterrupt:
            stop_pool(pool)
            raise
        pool.shutdown(wait=True)
        err = SimulationInterrupted("interrupted by the user")
        err.out = out  # type: ignore[attr-defined]
        raise err from None
    except BaseException:
        stop.set()
        stop_pool(pool)
        raise
    # the workers are idle: stopped, rather than waited for while their interpreters
    # tear down (0.3-0.5 s of CPU each, when the study's last plots want it)
    stop_pool(pool)
    return done


def _preload() -> None:
    from cdasys.solver.plots import preload
    try:
        preload()
    except Exception:  # noqa: BLE001 - only a head start
        pass


def _interrupt(pool: ProcessPoolExecutor) -> None:
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            os.kill(proc.pid, signal.SIGINT)
        except (OSError, AttributeError, TypeError):
            pass


# -- in the worker process ------------------------------------------------------------

_QUEUE: Any = None
_STOP: Any = None
_PREFIX = ""


class _Prefixed(io.TextIOBase):
    """stderr of a worker: each complete line written whole (one write to fd 2, so
    that lines of two workers never mix), prefixed with the controller's name."""

    def __init__(self) -> None:
        self.buf = ""

    def write(self, s: str) -> int:
        self.buf += s
        if "\n" in self.buf:
            *lines, self.buf = self.buf.split("\n")
            data = "".join(f"{_PREFIX}{ln}\n" for ln in lines)
            os.write(2, data.encode("utf-8", "replace"))
        return len(s)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


def _init_worker(q: Any, stop: Any, level: int, preload_now: bool) -> None:
    global _QUEUE, _STOP
    _QUEUE, _STOP = q, stop
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the simulator handles its own
    sys.stderr = _Prefixed()                       # type: ignore[assignment]
    logger = logging.getLogger("cdasys")
    logger.setLevel(level)
    h = logging.StreamHandler(sys.stderr)
    h.setFormatter(logging.Formatter("cdasys: %(message)s"))
    logger.addHandler(h)
    logger.propagate = False
    if preload_now:    # before the run, not beside it (its timings stay true)
        _preload()


def _task(path: str, overrides: dict[str, Any] | None, ctrl: str, meth: str, out: Path,
          command: list[str] | None, csv: str | None, mat: bool,
          settings: dict[str, Any]) -> ControllerRun:
    global _PREFIX
    if _STOP.is_set():
        return ControllerRun(meth, str(out / meth), error="not started (the study was "
                             "stopped)", interrupted=True)
    _PREFIX = f"[{meth}] "

    def send(run: ControllerRun) -> None:
        _QUEUE.put(run)
        _preload()      # once a worker, before its plot processes are forked

    run = controller_run(path, overrides, ctrl, meth, out, command, csv, mat,
                         send=send, settings=settings)
    if run.interrupted:      # Ctrl-C reached this worker: no further run starts here,
        _STOP.set()          # even before the study has seen its own interrupt
    return run
