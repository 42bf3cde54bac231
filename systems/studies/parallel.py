"""Workers for many small tasks: in this process, a local process pool, or a Dask
cluster, behind one `map`.

Used by the calibration (one task per operating point and iteration) and the data
generator. A task function must be importable (module level) and its arguments
picklable; the models a task needs are built once per worker process and cached
there (`closed_cycle.closed_cycle`).
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from ..yamlio import NetlistError


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a process pool now, its running tasks too (on an error or an interrupt). The
    processes are taken before shutdown, which forgets them: else the interpreter's exit
    waits for their tasks when only this process got the signal."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


class Workers:
    """`with Workers(jobs, scheduler) as w: results = w.map(fn, [args, ...])`.

    jobs = 1 and no scheduler: run in this process. jobs > 1: a pool of spawned
    processes that lives as long as the `with` block (so their caches do). scheduler:
    the address of a Dask scheduler (`tcp://host:8786`)."""

    def __init__(self, jobs: int = 1, scheduler: str | None = None):
        self.jobs = max(int(jobs or 1), 1)
        self.scheduler = scheduler
        self._pool: ProcessPoolExecutor | None = None
        self._client: Any = None

    def __enter__(self) -> Workers:
        if self.scheduler:
            try:
                from distributed import Client
            except ImportError:
                raise NetlistError("--scheduler needs Dask: pip install "
                                   "'dask[distributed]'", None) from None
            self._client = Client(self.scheduler, timeout="30s")
        elif self.jobs > 1:
            self._pool = ProcessPoolExecutor(max_workers=self.jobs,
                                             mp_context=mp.get_context("spawn"))
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._pool is not None:
            if exc[0] is not None:
                stop_pool(self._pool)       # on an error or an interrupt
            else:
                self._pool.shutdown(wait=True, cancel_futures=True)
        if self._client is not None:
            self._client.close()

    @property
    def where(self) -> str:
        if self.scheduler:
            return f"Dask at {self.scheduler}"
        return f"{self.jobs} local process{'es' if self.jobs > 1 else ''}"

    def map(self, fn: Callable[..., Any], args: Sequence[tuple]) -> list[Any]:
        """fn(*a) for every a in args, results in order."""
        if self._client is not None:
            futs = [self._client.submit(fn, *a, pure=False) for a in args]
            return self._client.gather(futs)
        if self._pool is not None:
            futs = [self._pool.submit(fn, *a) for a in args]
            return [f.result() for f in futs]
        return [fn(*a) for a in args]
