"""Engine-level data of a netlist (`engine:`) and the cylinder templates that use it.

    engine:
      cylinders: 6                       # n
      firing_order: [1, 5, 3, 6, 2, 4]   # evenly spaced firing TDCs (or tdc: [...] deg)
      deactivated: [4, 5, 6]             # the cylinders the CDA mode deactivates
      mode: all                          # all | cda: the mode at the start
      switch_cycles: []                  # cycles at which the ECU switches all <-> cda
      skip_fire: {from: 8, fire: [[1, 2, 3, 4, 5, 6], [1, 3, 5]]}   # optional
      sets: {bank_a: [1, 2, 3]}          # more named sets of cylinders (optional)

From it: the firing TDC of each cylinder, the sets `all`, `deactivated`, `firing` (not
deactivated) and those of `sets:`, and the templates of the netlist expanded:

- a component named `cyl{all}` (any prefix, any set) stands for one component per member
  i of the set (`cyl1`, `cyl2`, ...), its text values with `{i}` (the cylinder number)
  and `{tdc}` (its firing TDC, e.g. `240 deg`) substituted, and a value `{fires}` true,
  or false for a cylinder that never fires in the run (mode cda throughout: it is built
  without combustion); a later template of a subset
  (`cyl{deactivated}`) and an entry named for one cylinder (`cyl2`) merge on top;
- in a connection, a port written with `{SET}` (`cyl{all}.crank`) is every member's port
  in that one set; a connection with `{i}` or `{k}` (`[ecu.fuel.{i}, cyl{i}.fuel]`) is
  repeated for every member of `all`, or of the set of `{for: SET, connect: [...]}`;
  `{k}` is the member's position in the set (1, 2, ...), `{k+4}` that plus 4;
- names in `report:`, `plots:` and `summary:` lists with `{SET}` stand for every member.

The engine-level blocks (ECU, cycle monitor, MHSG controller, friction) declare which of
their parameters are engine data (`engine_parameters`, a class attribute); `inject` sets
them from here (systems/engine_inject.py). docs/topologies.md describes the format.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cdasys.components import units as U

from .overlay import where_of
from .yamlio import LDict, NetlistError, clip, did_you_mean

ENGINE_KEYS = {"cylinders", "firing_order", "tdc", "deactivated", "mode", "switch_cycles",
               "skip_fire", "sets"}
MODES = ("all", "cda")
BUILTIN_SETS = ("all", "deactivated", "firing")
MAX_CYLINDERS = 32


@dataclass
class Engine:
    """The engine data of a netlist, checked."""

    cylinders: int
    tdc: list[float]                       # firing TDC of cylinders 1..n [deg, 0..720)
    deactivated: list[int]                 # cylinder numbers (from 1)
    mode: str = "all"
    switch_cycles: list[int] = field(default_factory=list)
    skip_fire: list[list[int]] = field(default_factory=list)   # cylinders firing, per cycle
    skip_from: int = 1
    sets: dict[str, list[int]] = field(default_factory=dict)
    where: str = "?"
    wheres: dict[str, str] = field(default_factory=dict)

    @property
    def cda_mask(self) -> list[float]:
        """1 for each cylinder the CDA mode deactivates, 0 for the others."""
        return [1.0 if i in self.deactivated else 0.0 for i in range(1, self.cylinders + 1)]

    @property
    def skip_masks(self) -> list[float]:
        """The skip-fire pattern flattened: per cycle of the pattern, 1 for each cylinder
        that fires (n values per cycle)."""
        return [1.0 if i in fire else 0.0 for fire in self.skip_fire
                for i in range(1, self.cylinders + 1)]

    @property
    def firing_interval(self) -> float:
        return 720.0 / self.cylinders

    @property
    def evenly_spaced(self) -> bool:
        d = np.diff(np.sort(np.asarray(self.tdc) % 720.0), append=min(self.tdc) % 720 + 720)
        return bool(np.allclose(d, self.firing_interval, atol=1e-6))

    @property
    def deactivated_throughout(self) -> list[int]:
        """The cylinders that never fire in this run (CDA from the start, no switch and no
        skip-fire): built without combustion by the documented overlay."""
        if self.mode != "cda" or self.switch_cycles or self.skip_fire:
            return []
        return list(self.deactivated)

    def members(self, name: str, where: str) -> list[int]:
        if name == "all":
            return list(range(1, self.cylinders + 1))
        if name == "deactivated":
            return list(self.deactivated)
        if name == "firing":
            return [i for i in range(1, self.cylinders + 1) if i not in self.deactivated]
        if name in self.sets:
            return list(self.sets[name])
        raise NetlistError(f"no set of cylinders '{clip(name)}'", where,
                           did_you_mean(name, set(BUILTIN_SETS) | set(self.sets)) or
                           f"the sets: {', '.join([*BUILTIN_SETS, *self.sets])}")


# --------------------------------------------------------------------- reading


def engine_mode(doc: LDict, overrides: Any = None) -> str | None:
    """The mode asked for (engine.mode, or the override `engine.mode`), or None."""
    o = overrides.values.get("engine.mode") if overrides is not None else None
    if o is not None:
        return str(o[0])
    eng = doc.get("engine")
    if isinstance(eng, dict) and eng.get("mode") is not None:
        return str(eng["mode"])
    return "all" if isinstance(eng, dict) else None


def _cylinder_list(v: Any, n: int, what: str, w: str, allow_empty: bool = True
                   ) -> list[int]:
    if v is None:
        v = []
    if not isinstance(v, list) or not all(isinstance(x, int) and not isinstance(x, bool)
                                          for x in v):
        raise NetlistError(f"engine: {what} must be a list of cylinder numbers, not "
                           f"'{clip(v)}'", w, f"e.g. {what}: [1, {n}]")
    for x in v:
        if not 1 <= x <= n:
            raise NetlistError(f"engine: {what} names cylinder {x}, which does not exist "
                               f"(the engine has {n} cylinders, 1 to {n})", w,
                               f"use cylinder numbers from 1 to {n}")
    seen = [x for j, x in enumerate(v) if x in v[:j]]
    if seen:
        raise NetlistError(f"engine: {what} lists cylinder {seen[0]} twice", w,
                           "name each cylinder once")
    if not v and not allow_empty:
        raise NetlistError(f"engine: {what} is empty", w, f"e.g. {what}: [1]")
    return list(v)


def _angles(v: Any, n: int, w: str) -> list[float]:
    try:
        mag, unit = U.parse_quantity(v)
        if not U.same_dimension(unit, "rad"):
            raise U.UnitError(f"'{clip(v)}' is not an angle (write e.g. [0, 240, 480] deg)")
        deg = np.degrees(np.atleast_1d(U.to_si(mag, unit)))
    except U.UnitError as exc:
        raise NetlistError(f"engine: tdc: {exc}", w) from None
    if deg.size != n:
        raise NetlistError(f"engine: tdc has {deg.size} angles for {n} cylinders", w,
                           "give the firing TDC of each cylinder, 1 to n")
    deg = np.mod(deg, 720.0)
    for a in range(n):
        for b in range(a + 1, n):
            d = abs(deg[a] - deg[b])
            if min(d, 720.0 - d) < 1e-6:
                raise NetlistError(f"engine: tdc gives cylinders {a + 1} and {b + 1} the same "
                                   f"firing TDC ({deg[a]:g} deg)", w,
                                   "each cylinder fires at its own angle of the 720 deg cycle")
    return [float(x) for x in deg]


def read_engine(doc: LDict, overrides: Any = None) -> Engine | None:
    """The `engine:` section of a (merged) netlist, with `engine.*` overrides, checked."""
    eng = doc.get("engine")
    ov = {k[len("engine."):]: v for k, v in (overrides.values.items() if overrides else [])
          if k.startswith("engine.")}
    if eng is None:
        if ov:
            k = next(iter(ov))
            raise NetlistError(f"engine.{k}: this netlist has no engine: section", ov[k][1],
                               "engine data is a section of the netlist (docs/topologies.md)")
        return None
    if not isinstance(eng, dict):
        raise NetlistError("'engine' must be a mapping", where_of(doc, "engine"),
                           "e.g. engine: {cylinders: 4, firing_order: [1, 3, 4, 2]}")
    # a key set to null (an overlay dropping the base's firing_order for tdc) is absent
    vals: dict[str, tuple[Any, str]] = {k: (v, where_of(eng, k)) for k, v in eng.items()
                                        if v is not None}
    for k in eng:
        if k not in ENGINE_KEYS:
            raise NetlistError(f"engine: unknown key '{clip(k)}'", where_of(eng, k),
                               did_you_mean(k, ENGINE_KEYS) or
                               f"its keys: {', '.join(sorted(ENGINE_KEYS))}")
    for k, (v, w) in ov.items():
        if k not in ENGINE_KEYS:
            raise NetlistError(f"engine.{clip(k)}: no such engine datum", w,
                               did_you_mean(k, ENGINE_KEYS) or
                               f"the engine data: {', '.join(sorted(ENGINE_KEYS))}")
        overrides.used.add(f"engine.{k}")
        vals[k] = (v, w)
    where = where_of(doc, "engine")
    n, wn = vals.get("cylinders", (None, where))
    if isinstance(n, str) and n.strip().isdigit():
        n = int(n)
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_CYLINDERS:
        raise NetlistError(f"engine: cylinders must be a whole number from 1 to "
                           f"{MAX_CYLINDERS}, not '{clip(n)}'", wn, "e.g. cylinders: 4")
    if ("firing_order" in vals) == ("tdc" in vals):
        raise NetlistError("engine: give either firing_order (evenly spaced) or tdc (the "
                           "firing TDC of each cylinder)", where,
                           "e.g. firing_order: [1, 3, 4, 2]")
    if "firing_order" in vals:
        fo, w = vals["firing_order"]
        order = _cylinder_list(fo, n, "firing_order", w)
        missing = [i for i in range(1, n + 1) if i not in order]
        if missing:
            raise NetlistError(f"engine: firing_order leaves out cylinder {missing[0]}", w,
                               f"list each of the {n} cylinders once")
        tdc = [0.0] * n
        for k, c in enumerate(order):
            tdc[c - 1] = k * 720.0 / n
    else:
        v, w = vals["tdc"]
        tdc = _angles(v, n, w)
    deac = _cylinder_list(vals.get("deactivated", ([], where))[0], n, "deactivated",
                          vals.get("deactivated", ([], where))[1])
    if len(deac) == n:
        raise NetlistError("engine: deactivated names every cylinder", vals["deactivated"][1],
                           "at least one cylinder must fire in the CDA mode")
    mode, wm = vals.get("mode", ("all", where))
    if mode not in MODES:
        raise NetlistError(f"engine: mode must be one of {', '.join(MODES)}, not "
                           f"'{clip(mode)}'", wm, did_you_mean(mode, MODES))
    sw, wsw = vals.get("switch_cycles", ([], where))
    if not isinstance(sw, list) or not all(isinstance(x, int) and not isinstance(x, bool)
                                           and x >= 1 for x in sw):
        raise NetlistError(f"engine: switch_cycles must be a list of cycle numbers (from 1), "
                           f"not '{clip(sw)}'", wsw, "e.g. switch_cycles: [12, 28]")
    if (mode == "cda" or sw) and not deac:
        raise NetlistError("engine: the CDA mode needs deactivated cylinders", wm if
                           mode == "cda" else wsw, "add deactivated: [...] to engine:")
    sets: dict[str, list[int]] = {}
    sv, wsv = vals.get("sets", ({}, where))
    if not isinstance(sv, dict):
        raise NetlistError("engine: sets must be a mapping of name: [cylinders]", wsv)
    for name, members in sv.items():
        w = where_of(sv, name) if isinstance(sv, LDict) else wsv
        if name in BUILTIN_SETS or not re.fullmatch(r"[A-Za-z_]\w*", str(name)):
            raise NetlistError(f"engine: sets: '{clip(name)}' is a built-in set or not a "
                               "name", w, "choose another name")
        sets[str(name)] = _cylinder_list(members, n, f"sets: {name}", w, allow_empty=False)
    skip: list[list[int]] = []
    skip_from = 1
    sk, wsk = vals.get("skip_fire", (None, where))
    if sk is not None:
        if not isinstance(sk, dict) or set(sk) - {"from", "fire"} or "fire" not in sk:
            raise NetlistError("engine: skip_fire must be {from: CYCLE, fire: [[cylinders "
                               "firing in one cycle], ...]}", wsk,
                               "e.g. skip_fire: {from: 6, fire: [[1, 2, 3, 4], [2, 3]]}")
        fire = sk["fire"]
        if not isinstance(fire, list) or not fire:
            raise NetlistError("engine: skip_fire: fire must be a list of cylinder lists",
                               wsk)
        skip = [_cylinder_list(f, n, "skip_fire: fire", wsk, allow_empty=False)
                for f in fire]
        skip_from = sk.get("from", 1)
        if not isinstance(skip_from, int) or isinstance(skip_from, bool) or skip_from < 1:
            raise NetlistError(f"engine: skip_fire: from must be a cycle number (from 1), "
                               f"not '{clip(skip_from)}'", wsk)
        if mode != "all" or sw:
            raise NetlistError("engine: skip_fire runs in mode all, without switch_cycles",
                               wsk, "drop mode: cda / switch_cycles, or skip_fire")
    return Engine(n, tdc, deac, str(mode), list(sw), skip, int(skip_from), sets, where,
                  {k: w for k, (_, w) in vals.items()})


def apply_engine(doc: LDict, overrides: Any = None) -> Engine | None:
    """Read the engine data and expand the templates of `doc` in place (once)."""
    if getattr(doc, "engine_applied", False):
        return getattr(doc, "engine_data", None)
    from .templates import expand_components, expand_connections, expand_names
    eng = read_engine(doc, overrides)
    expand_components(doc, eng)
    expand_connections(doc, eng)
    for k in ("report", "plots", "summary"):
        if doc.get(k) is not None:
            doc[k] = expand_names(doc[k], eng, where_of(doc, k))
    doc.engine_applied = True  # type: ignore[attr-defined]
    doc.engine_data = eng  # type: ignore[attr-defined]
    return eng


def displacement(bore: float, stroke: float) -> float:
    return math.pi / 4 * bore * bore * stroke
