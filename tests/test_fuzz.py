"""The mutation fuzz of issue 13: 2,000 mutants of the examples and 200 of the engine
netlists (cdasys/fuzz.py, docs/robustness.md) in at most 150 s: no internal error (a
traceback, before), no hang, and every error one line with its file and line."""

from __future__ import annotations

import time

from cdasys import fuzz


def test_fuzz_campaign():
    t0 = time.perf_counter()
    outcomes = fuzz.campaign(2000, 200, seed=13, limit=5.0)
    seconds = time.perf_counter() - t0
    print(fuzz.summary(outcomes, seconds))
    bad = [o for o in outcomes if o.kind not in ("accepted", "error")]
    assert not bad, "\n".join(f"{o.kind} #{o.mutant.index} {o.mutant.file} "
                              f"({o.mutant.how[:80]}): {o.message[:300]}" for o in bad[:10])
    assert len(outcomes) == 2200
    assert sum(o.kind == "error" for o in outcomes) > 1500   # the mutants are mostly bad
    assert sum(o.mutant.model in {m for m, _ in fuzz.ENGINES} for o in outcomes) == 200
    assert seconds <= 150, seconds


def test_mutants_are_reproducible():
    a = [(m.file, m.text, m.sets) for m in fuzz.mutants(30, 7, fuzz.EXAMPLES)]
    b = [(m.file, m.text, m.sets) for m in fuzz.mutants(30, 7, fuzz.EXAMPLES)]
    assert a == b and len({t for _, t, _ in a}) > 20
