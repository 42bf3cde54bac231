"""What a run shows while it runs, and what it keeps quiet.

- `Progress`: a tqdm bar in a terminal or a notebook; in a pipe, a file or under nohup,
  plain lines (at most one a second, flushed). Engine runs count cycles, and when a
  sampled block reports its distance to a steady state (`SampledBlock.convergence`),
  the bar counts to the cycle where the residual is expected to reach the criterion
  (from its rate of decrease), not to the cycle cap.
- `quiet_solver`: the SUNDIALS/CasADi messages printed during an integrator call go to
  the `cdasys` logger at debug level (shown with `-v`), not to the screen.
- `watch_interrupts`: Ctrl-C during an integrator call reaches CasADi, which turns it
  into a right-hand-side failure; the flag tells the simulator it was the user.
"""

from __future__ import annotations

import io
import logging
import math
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

log = logging.getLogger("cdasys")
CYCLE = 4 * math.pi


class _Lines(io.TextIOBase):
    """A text stream whose lines go to the logger at debug level."""

    def __init__(self) -> None:
        self.buf = ""

    def write(self, s: str) -> int:
        self.buf += s
        while "\n" in self.buf:
            line, self.buf = self.buf.split("\n", 1)
            if line.strip():
                log.debug("solver: %s", line.strip())
        return len(s)


@contextmanager
def quiet_solver() -> Iterator[None]:
    """Route what CasADi and SUNDIALS print (through Python's sys.stderr/stdout) to the
    debug log for the duration of the block."""
    old_err, old_out = sys.stderr, sys.stdout
    sink = _Lines()
    sys.stderr = sys.stdout = sink  # type: ignore[assignment]
    try:
        yield
    finally:
        sys.stderr, sys.stdout = old_err, old_out
        if sink.buf.strip():
            log.debug("solver: %s", sink.buf.strip())


class watch_interrupts:
    """While active (main thread only), a SIGINT sets `hit` and raises KeyboardInterrupt
    as usual; CasADi swallows that exception inside an integrator call, `hit` stays.
    A further SIGINT while the run is already stopping (a terminal's Ctrl-C reaches a
    study's workers and the study forwards its own) is ignored: it would otherwise
    break off the keeping of what was computed."""

    def __init__(self) -> None:
        self.hit = False
        self._old: Any = None

    def _handler(self, signum: int, frame: Any) -> None:
        if self.hit:
            return
        self.hit = True
        raise KeyboardInterrupt

    def __enter__(self) -> watch_interrupts:
        if threading.current_thread() is threading.main_thread():
            try:
                self._old = signal.signal(signal.SIGINT, self._handler)
            except (ValueError, OSError):
                self._old = None
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def _in_notebook() -> bool:
    try:
        from IPython import get_ipython  # type: ignore[import-not-found]
    except ImportError:
        return False
    ip = get_ipython()
    return ip is not None and type(ip).__name__ == "ZMQInteractiveShell"


class Progress:
    """The progress of one run: `update(done, blocks)` after every segment."""

    def __init__(self, total: float, label: str, enabled: bool = True,
                 crank: bool = False, stream: Any = None):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.crank = crank
        self.scale = 1.0 / CYCLE if crank else 1.0
        self.cap = total * self.scale
        self.unit = "cycles" if crank else "s"
        self.label = label
        self.t0 = time.perf_counter()
        self.last_line = self.t0        # lines (and bars) once a run has taken a second
        self.shown = False
        self.history: list[float] = []
        self.bar: Any = None
        self.text = ""
        if not enabled:
            return
        tty = getattr(self.stream, "isatty", lambda: False)()
        if tty or _in_notebook():
            from tqdm.auto import tqdm
            # no monitor thread: the plots are drawn in forked processes after the run,
            # which wants this process single-threaded (solver/plots.py)
            tqdm.monitor_interval = 0
            self.bar = tqdm(total=round(self.cap, 6), desc=label, unit=self.unit,
                            file=self.stream, dynamic_ncols=True, mininterval=0.3,
                            delay=1.0,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.4g}/"
                                       "{total:.4g} {unit} [{elapsed}<{remaining}]"
                                       "{postfix}")

    def _target(self, done: float, conv: dict[str, Any] | None) -> tuple[float, str]:
        """The count the bar goes to, and the text after it."""
        if conv is None:
            return self.cap, ""
        r = float(conv["residual"])
        if math.isfinite(r):
            self.history.append(max(r, 1e-12))
        steady, needed = int(conv.get("steady", 0)), int(conv.get("needed", 1))
        post = (f"residual {r:.3g}" if math.isfinite(r) else "residual -") + \
            f" (converged at <= 1, {steady}/{needed} cycles)"
        left = float(needed - steady)
        if not math.isfinite(r):
            return self.cap, post
        if r > 1.0:
            h = self.history[-4:]
            rate = (h[-1] / h[0]) ** (1.0 / (len(h) - 1)) if len(h) > 1 else 1.0
            if rate >= 0.98:
                return self.cap, post + ", not yet converging"
            left += math.log(r) / -math.log(rate)
        return min(self.cap, done + max(left, 0.0)), post

    def update(self, done: float, blocks: list[Any] | None = None) -> None:
        if not self.enabled:
            return
        done *= self.scale
        conv = None
        for _, b in blocks or []:
            fn = getattr(b, "convergence", None)
            c = fn() if fn else None
            if c is not None:
                conv = c
                break
        fresh = conv is not None and conv.get("cycle") != getattr(self, "_cycle", None)
        if fresh:
            self._cycle = conv.get("cycle")  # type: ignore[union-attr]
        target, post = self._target(done, conv) if fresh or conv is None else (
            self._last_target, self.text)
        self._last_target, self.text = target, post
        if self.bar is not None:
            self.bar.total = round(max(target, done), 6)
            self.bar.n = round(done, 6)
            self.bar.set_postfix_str(post, refresh=False)
            self.bar.refresh()
            return
        now = time.perf_counter()
        if now - self.last_line >= 1.0:
            self._line(done, target, post)
            self.last_line = now
            self.shown = True

    def _line(self, done: float, target: float, post: str) -> None:
        el = time.perf_counter() - self.t0
        frac = done / target if target > 0 else 1.0
        self.stream.write(f"{self.label}: {100 * min(frac, 1):3.0f}% {done:.4g}/"
                          f"{target:.4g} {self.unit}, {el:.1f} s"
                          + (f", {post}" if post else "") + "\n")
        self.stream.flush()

    def close(self, done: float | None = None) -> None:
        if not self.enabled:
            return
        if self.bar is not None:
            if done is not None:
                self.bar.n = round(done * self.scale, 6)
                self.bar.total = max(self.bar.n, 1e-9)
                self.bar.refresh()
            self.bar.close()
        elif done is not None and self.shown:
            self._line(done * self.scale, done * self.scale, self.text)
