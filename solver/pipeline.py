"""The compile pipeline as named steps, from components and connections to a CasADi DAE.

    check_units -> instantiate -> connect -> eliminate_aliases -> check_balance
        -> reduce_index -> sort_blt -> solve_blocks

`compile_model` runs them all and keeps each intermediate result in `Compiled.stages`
so that it can be inspected (`cdasys check --verbose` prints them).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Any

from cdasys.components.base import Component
from cdasys.components.fluid.streams import M_FLOW_SMALL

from .dae import DAE, solve_blocks
from .flat import FlatSystem
from .flatten import Connection, check_balance, connect, eliminate_aliases, instantiate
from .structure import Block, reduce_index, sort_blt

STEPS = ("instantiate", "connect", "eliminate_aliases", "check_balance", "reduce_index",
         "sort_blt", "solve_blocks")


@dataclass
class Compiled:
    components: dict[str, Component]
    connections: list[Connection]
    flat: FlatSystem
    blocks: list[Block]
    dae: DAE
    stages: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    def counts(self) -> dict[str, int]:
        f = self.flat
        return {
            "components": len(self.components),
            "equations": len(f.eqs),
            "variables": len([v for v in f.vars.values() if v.kind not in
                              ("param", "discrete", "table")]),
            "aliases": len(f.aliases),
            "states": len(self.dae.x),
            "algebraics": len(self.dae.z),
            "parameters": len(self.dae.p),
            "held_inputs": len(self.dae.d),
            "blocks": len(self.blocks),
            "largest_block": max((len(b.eqs) for b in self.blocks), default=0),
        }


def compile_model(components: dict[str, Component], connections: list[Connection], *,
                  check_units: bool = True, m_flow_small: float = M_FLOW_SMALL) -> Compiled:
    """Run every compile step; raises CompileError (or a subclass) naming the culprit."""
    timings: dict[str, float] = {}
    stages: dict[str, Any] = {}

    def timed(name: str, fn: Any, *a: Any, **k: Any) -> Any:
        t0 = _time.perf_counter()
        r = fn(*a, **k)
        timings[name] = _time.perf_counter() - t0
        stages[name] = _stage_summary(a[0] if a and isinstance(a[0], FlatSystem) else r)
        return r

    flat = timed("instantiate", instantiate, components, check=check_units)
    timed("connect", connect, flat, connections, m_flow_small=m_flow_small)
    timed("eliminate_aliases", eliminate_aliases, flat)
    timed("check_balance", check_balance, flat)
    timed("reduce_index", reduce_index, flat)
    blocks = timed("sort_blt", sort_blt, flat)
    dae = timed("solve_blocks", solve_blocks, flat, blocks)
    stages["sort_blt"] = {"blocks": len(blocks),
                          "largest_block": max((len(b.eqs) for b in blocks), default=0)}
    stages["solve_blocks"] = dae.summary()
    return Compiled(components, connections, flat, blocks, dae, stages, timings)


def _stage_summary(flat: Any) -> dict[str, int]:
    if isinstance(flat, FlatSystem):
        return flat.summary()
    return {}
