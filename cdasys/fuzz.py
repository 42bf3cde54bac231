"""A seeded mutation fuzzer for the netlist reader and checker (docs/robustness.md).

Each mutant (cdasys/mutations.py) is a copy of the project's netlists (`models/`, YAML
files only) with one or two changes to one file of one model (its own file, or a file it
extends or uses as a subsystem), and optionally some `--set` overrides: on the text, on
the parsed document, or one of the known bombs (aliases, nesting, long text, big
numbers, exponent towers). Run from a checkout of cdasys (it reads `models/`).

Every mutant is checked in-process as `cdasys check` would check it and classified:

- `accepted`: it is a valid netlist (nothing to say);
- `error`: one line, starting with `file:line:` (or `--set NAME:`) — what is wanted;
- `unlocated`, `multiline`: an error without a place, or on more than one line;
- `internal`: an exception no check turned into a message (a traceback, before);
- `hang`: longer than the time limit.

Examples compile (the whole check); the engine netlists are checked up to and
including the build of their components (the compile of the engine takes seconds:
`--compile-engine` does it too).

    python -m cdasys.fuzz --mutants 100000 --seed 1          # the reviewer's run
    python -m cdasys.fuzz --mutants 200 --engine 20 --show    # a quick look
"""

from __future__ import annotations

import argparse
import contextlib
import io
import re
import shutil
import signal
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .mutations import ENGINES, EXAMPLES, MODELS, Mutant, mutants

__all__ = ["ENGINES", "EXAMPLES", "Mutant", "Outcome", "campaign", "check", "mutants", "run",
           "summary"]

OUTCOMES = ("accepted", "error", "unlocated", "multiline", "internal", "hang")
LOCATED = re.compile(r"^(?:error|warning): (?:[^\s:]+:[1-9]\d*|--set [^\s:]+|--set '.*?'|"
                     r"override [^\s:]+): ")


@dataclass
class Outcome:
    kind: str
    message: str
    seconds: float
    mutant: Mutant


# ----------------------------------------------------------------------- checking


class _Timeout(BaseException):
    pass


def _alarm(signum: int, frame: Any) -> None:
    raise _Timeout


def check(path: Path, sets: list[str], compile_model: bool = True, *,
          libraries: bool = False) -> tuple[str, str]:
    """(outcome kind, message) of checking a netlist as `cdasys check` does."""
    from cdasys.commands import CliError, _parse_sets
    from cdasys.components.base import ComponentError
    from cdasys.failures import describe
    from cdasys.solver.flatten import CompileError
    from cdasys.systems.model import load
    from cdasys.systems.yamlio import NetlistError
    try:
        with contextlib.redirect_stdout(io.StringIO()), \
                contextlib.redirect_stderr(io.StringIO()):
            model = load(path, _parse_sets(sets), libraries=libraries)
            if compile_model:
                model.compile()
                model.check_experiment()
        return "accepted", ""
    except (NetlistError, CompileError, ComponentError, CliError) as exc:
        msg = f"error: {' '.join(str(exc).split())}"
        raw = str(exc)
    except _Timeout:
        raise
    except Exception as exc:  # noqa: BLE001 - classified, as main() does
        text, code = describe(exc)
        return ("internal" if code != 2 else "error"), f"error: {text}"
    if "\n" in raw.strip():
        return "multiline", msg
    if not LOCATED.match(msg):
        return "unlocated", msg
    return "error", msg


def run(muts: Iterator[Mutant], limit: float = 5.0, engine: set[str] | None = None,
        compile_engine: bool = False, on_outcome: Any = None) -> list[Outcome]:
    """Check every mutant in a scratch copy of models/; a mutant that takes longer than
    `limit` seconds is a hang."""
    out: list[Outcome] = []
    engine = engine or set()
    old = signal.signal(signal.SIGALRM, _alarm)
    with tempfile.TemporaryDirectory(prefix="cdasys-fuzz-") as tmp:
        root = Path(tmp) / "models"
        shutil.copytree(MODELS, root, ignore=lambda d, fs: [
            f for f in fs if not (Path(d, f).is_dir() or f.endswith(".yaml"))])
        try:
            for m in muts:
                target = root / m.file
                saved = target.read_text()
                if m.text is not None:
                    target.write_text(m.text)
                t0 = time.perf_counter()
                signal.setitimer(signal.ITIMER_REAL, limit)
                try:
                    kind, msg = check(root / m.model, m.sets,
                                      compile_engine or m.model not in engine)
                except _Timeout:
                    kind, msg = "hang", f"more than {limit:g} s"
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
                    target.write_text(saved)
                o = Outcome(kind, msg, time.perf_counter() - t0, m)
                out.append(o)
                if on_outcome:
                    on_outcome(o)
        finally:
            signal.signal(signal.SIGALRM, old)
    return out


def set_names(models: list[tuple[str, list[str]]]) -> dict[str, list[str]]:
    """component.parameter names of each model, for `--set` mutations."""
    from cdasys.systems.model import load
    out = {}
    for main, _ in models:
        m = load(MODELS / main)
        out[main] = [f"{p}.{k}" for p, s in m.expanded.components.items() for k in s.params]
    return out


def campaign(n_examples: int, n_engine: int, seed: int = 1, limit: float = 5.0,
             compile_engine: bool = False, on_outcome: Any = None) -> list[Outcome]:
    """The fuzz run of the test suite and of `python -m cdasys.fuzz`."""
    names = set_names(EXAMPLES + ENGINES)

    def all_mutants() -> Iterator[Mutant]:
        yield from mutants(n_examples, seed, EXAMPLES, names)
        yield from mutants(n_engine, seed, ENGINES, names, start=10 ** 9)

    return run(all_mutants(), limit, {m for m, _ in ENGINES}, compile_engine, on_outcome)


def summary(outcomes: list[Outcome], seconds: float) -> str:
    c = Counter(o.kind for o in outcomes)
    slow = max((o.seconds for o in outcomes), default=0.0)
    return (f"{len(outcomes)} mutants in {seconds:.1f} s: " +
            ", ".join(f"{k} {c.get(k, 0)}" for k in OUTCOMES) +
            f"; slowest {slow:.2f} s")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m cdasys.fuzz", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mutants", type=int, default=2000, help="mutants of the examples")
    p.add_argument("--engine", type=int, default=None,
                   help="mutants of the engine netlists (default: a tenth of --mutants)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--limit", type=float, default=5.0, help="seconds before a hang")
    p.add_argument("--compile-engine", action="store_true",
                   help="compile the engine mutants too (seconds each)")
    p.add_argument("--show", action="store_true", help="print every error message")
    a = p.parse_args(argv)
    n_engine = a.mutants // 10 if a.engine is None else a.engine
    bad = []
    t0 = time.perf_counter()

    def report(o: Outcome) -> None:
        if o.kind not in ("accepted", "error"):
            bad.append(o)
            print(f"{o.kind}: #{o.mutant.index} {o.mutant.file} ({o.mutant.how[:80]}): "
                  f"{o.message[:300]}", flush=True)
        elif a.show and o.kind == "error":
            print(o.message[:200])

    outs = campaign(a.mutants, n_engine, a.seed, a.limit, a.compile_engine, report)
    print(summary(outs, time.perf_counter() - t0))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
