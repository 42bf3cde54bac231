"""Integration of a compiled model, with sampled blocks and crank events between segments.

The run is cut into segments at the sample instants of the sampled blocks (a time, or a
crank angle) and at components' crank events; each segment is one call of a CVODES/IDAS
integrator over a normalised grid (`segments.py`), so the right-hand side stays compiled
CasADi and no zero-crossing events are used (`casadi-notes.md`: cvodes/idas events gave
silently wrong results as a sample clock). Sample instants at crank angles are exact because, in the
crank domain, the independent variable of the integrator is the crank angle itself and
time is a state.

What runs in Python per segment is small: the integrator call (numpy arrays in place,
CasADi's buffer interface), the run-time outputs (only the signals that the blocks and
events read, one compiled call per segment; on the cvode_c path computed in its C loop),
the events and blocks due at its end. The
signals of the result are computed once, after the run, from the stored states (one
compiled call per segment, `outputs.py`). Between segments the blocks are called in
netlist order with their inputs at the instant and buffers of them over the interval
since their last sample; their outputs are held (zero-order hold) as inputs `d` of the
DAE until their next sample.

Integrator settings: the accounting integrals are CVODES quadratures without error
control (Experiment.quad_error_control), and the Newton iteration converges to 1 % of
the error tolerance (nonlin_conv_coeff 0.01, against CVODES's 0.1: fewer failed steps on
the engine's flow reversals, measured in docs/pipeline.md).
"""

from __future__ import annotations

import logging
import math
import os
import time as _time
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from cdasys.components.base import SampledBlock

from .blocks import Blocks
from .bounds import check_bounds
from .ccode import compile_functions
from .dae import output_function, segment_functions, split_quadratures
from .errors import SimulationError, SimulationInterrupted
from .events import CrankEvents, EventError
from .experiment import Experiment, select_outputs
from .outputs import OutputEvaluator
from .pipeline import Compiled
from .progress import Progress, watch_interrupts
from .results import Result
from .segments import (  # noqa: F401
    EXACT_ACCOUNT_SCALE,
    INTEGRATOR_DEFAULTS,
    SOLVER_STATS,
    SegmentIntegration,
    _error_test_scaling,
)

log = logging.getLogger("cdasys")


def _unique(names: list[str]) -> list[str]:
    return list(dict.fromkeys(names))


class Simulator(SegmentIntegration):
    """Holds the segment functions and integrators of one compiled model."""

    def __init__(self, compiled: Compiled, exp: Experiment):
        exp.validate()
        self.c = compiled
        self.dae = dae = _error_test_scaling(compiled.dae, exp)
        self.exp = exp
        self.blocks: list[tuple[str, SampledBlock]] = [
            (n, b) for n, b in compiled.flat.blocks.items()]  # type: ignore[attr-defined]
        self.d_index = {n: i for i, n in enumerate(dae.d)}
        self._x_index = {n: i for i, n in enumerate(dae.x)}
        #: the signals of the Result
        self.selected = select_outputs(dae.names, exp.outputs)
        if exp.domain == "crank" and exp.crank not in self.selected:
            self.selected.append(exp.crank)  # type: ignore[arg-type]
        self.out_names = self.selected
        self.events = CrankEvents(compiled.components, exp.domain)
        self._blocks = Blocks(self.blocks, compiled.flat, self.d_index)
        #: what the blocks and events read during the run (computed on every segment)
        self.run_names = _unique(self._blocks.input_names(dae.names)
                                 + self.events.needed(dae.names)
                                 + ([exp.crank] if exp.domain == "crank" else []))
        # and the bounded variables that are not states (solver/bounds.py)
        from .bounds import Bounds
        self._bounds = Bounds(compiled)
        self.run_names = _unique(self.run_names + [self._bounds.names[i] for i in
                                                   self._bounds.other_rows])
        self.run_rows = {n: i for i, n in enumerate(self.run_names)}
        self.events.index(self.run_names)
        self._blocks.index(self.run_names)
        t0 = _time.perf_counter()
        seg = segment_functions(dae, exp.domain, exp.crank)
        outs = [output_function(dae, self.run_names, "cdasys_out_run"),
                output_function(dae, self.selected, "cdasys_out_all")]
        #: the run-time outputs, symbolic (the C integrator evaluates them in its loop)
        self._out_run_sym = outs[0]
        self.build_time = _time.perf_counter() - t0
        #: size of the right-hand side (instructions of the function the Newton
        #: iteration evaluates) and of the accounting integrals
        self.rhs_operations = int(seg.dyn.n_instructions())
        self.quad_operations = int(seg.quad.n_instructions())
        self.cached = None
        self.compile_time = 0.0
        f = seg.f
        if exp.compiled:
            t0 = _time.perf_counter()
            f, outs, self.cached = compile_functions(seg, outs)
            self.compile_time = _time.perf_counter() - t0
        self.f, self.key = f, seg.key
        #: the symbolic DAE function (derivatives for the start's algebraic loop solve:
        #: the compiled oracle has none of its own)
        self.f_sx = seg.f
        self.out = outs[1]
        threads = max(1, min(2, os.cpu_count() or 1))
        self.out_run = OutputEvaluator(outs[0])
        self.out_run.warm()         # built with the simulator, not in the first cycle
        self.out_all = OutputEvaluator(outs[1], threads=threads)
        self.dyn, self.quad = split_quadratures(
            dae, exp.crank if exp.domain == "crank" else None)
        self._integrators: dict[tuple[float, ...], ca.Function] = {}
        #: extra options of the CasADi integrator (e.g. {"linear_solver": "csparse"})
        self.integrator_options: dict[str, Any] = {}
        #: a peer integrator (benchmarks: scipy on the same functions), or None
        self.peer: Any = None
        self.run_time = 0.0
        self.split: dict[str, float] = {}
        #: integrator statistics summed over the run's segments (CVODES/IDAS counters)
        self.solver_stats: dict[str, int] = dict.fromkeys(SOLVER_STATS, 0)
        self.plugin = exp.solver if exp.solver != "auto" else ("cvodes" if dae.is_ode
                                                                 else "idas")
        if self.plugin in ("cvodes", "cvode_c") and not dae.is_ode:
            raise ValueError("the model has algebraic loops left as algebraic variables "
                             f"({', '.join(dae.z[:4])}): use solver idas or auto")
        self.cvode_c = self._build_cvode_c() if self.plugin == "cvode_c" else None
        self._interrupts: Any = None

    def _build_cvode_c(self) -> Any:
        """The C integrator of solver/cvode_c.py, compiled (or loaded) now; without
        SUNDIALS or a compiler, a warning and CasADi's CVODES."""
        from .cvode_c import CVodeC
        from .errors import CompileError
        c = CVodeC(self.f_sx, self.exp.rtol, self.exp.atol, self.exp.max_num_steps,
                   INTEGRATOR_DEFAULTS["nonlin_conv_coeff"], self._out_run_sym,
                   (self.dyn, self.quad, len(self.dae.x), self.exp.domain == "crank"))
        t0 = _time.perf_counter()
        try:
            c.build()
        except CompileError as exc:
            log.warning("experiment.solver cvode_c: %s (%s); integrating with CasADi's "
                        "CVODES instead", exc.message, exc.hint)
            self.plugin = "cvodes"
            return None
        self.compile_time += _time.perf_counter() - t0
        return c

    def interrupted(self) -> bool:
        return self._interrupts is not None and bool(self._interrupts.hit)

    # -- the run --------------------------------------------------------------------
    def run(self, on_segment: Callable[[float], None] | None = None,
            start: dict[str, Any] | None = None) -> Result:
        """Integrate from start to stop; blocks and events between segments. `start`: a
        `final_state` of an earlier run to continue from (its blocks restart). The wall
        time of the run (without building and compiling) is kept in `run_time`."""
        t_wall = _time.perf_counter()
        self.split = {"integration": 0.0, "outputs": 0.0, "sampled blocks": 0.0}
        self._blocks.time = 0.0
        self.solver_stats = dict.fromkeys(SOLVER_STATS, 0)
        self.last_time = self.exp.start_time
        log.info("integration: %s, %d states, %d outputs", self.plugin, len(self.dae.x),
                 len(self.selected))
        try:
            with watch_interrupts() as self._interrupts:
                return self._run(on_segment, start)
        finally:
            self.run_time = _time.perf_counter() - t_wall
            self.split["sampled blocks"] = self._blocks.time
            self.split["events and Python"] = self.run_time - sum(self.split.values())

    def _schedule(self, s0: float, s_end: float, crank: bool
                  ) -> tuple[dict[float, list[int]], list[float], float]:
        """Sample instants of the blocks, the fixed segment ends, the output step."""
        exp = self.exp
        step_out = (exp.output_angle or math.radians(1.0)) if crank else (
            exp.output_interval or (s_end - s0) / 500.0)
        instants: dict[float, list[int]] = {}
        for bi, (_, b) in enumerate(self.blocks):
            if (b.clock_domain == "crank") != crank:
                raise ValueError(
                    f"sampled block {b.name} has a {b.clock_domain} period but the "
                    f"experiment runs in the {exp.domain} domain"
                    + (": set experiment.domain: crank and experiment.crank" if not crank
                       else ": give its period in crank degrees"))
            per, off = float(b.param["period"]), float(b.param.get("offset") or 0.0)
            res_b = b.param.get("resolution")
            if res_b:
                step_out = min(step_out, float(res_b))
            kk = math.ceil((s0 - off) / per - 1e-9)
            while off + kk * per <= s_end + 1e-12:
                instants.setdefault(round(off + kk * per, 12), []).append(bi)
                kk += 1
        # known jumps of sources (a step's start time): segment ends, no block call
        jumps: set[float] = set()
        if not crank:
            for comp in self.c.components.values():
                jumps.update(round(float(te), 12) for te in comp.time_events())
        fixed = sorted(s_ for s_ in set(instants) | jumps if s0 < s_ < s_end)
        fixed.append(s_end)
        return instants, fixed, step_out

    def _run(self, on_segment: Callable[[float], None] | None,
             start: dict[str, Any] | None) -> Result:
        dae, exp = self.dae, self.exp
        crank = exp.domain == "crank"
        nx_ = len(dae.x)
        p = dae.p0.copy()
        if start is not None:
            x, z, d = (np.array(start[k], dtype=float) for k in ("x", "z", "d"))
            s0, t_cur = float(start["s"]), float(start["t"])
            if "x_nom" in start and nx_:
                # scaled by another simulator's nominal values (the exact accounts'
                # scaling depends on experiment.quad_error_control)
                x[:nx_] *= np.asarray(start["x_nom"], dtype=float) / dae.x_nom
        else:
            d = dae.d0.copy()
            x = (dae.x0 / dae.x_nom).copy() if nx_ else np.zeros(1)
            z = (dae.z0 / dae.z_nom).copy() if len(dae.z) else np.zeros(0)
            t_cur = exp.start_time
            s0 = float(dae.x0[dae.x.index(exp.crank)]) if crank else exp.start_time
            if crank:
                x = np.concatenate([x, [exp.start_time]])
        if crank:
            s_end = float(exp.stop_angle) if start is None else \
                s0 + float(exp.stop_angle) - float(dae.x0[dae.x.index(exp.crank)])
        else:
            s_end = float(exp.stop_time)  # type: ignore[arg-type]
        instants, fixed, step_out = self._schedule(s0, s_end, crank)
        self.step_out, self.s0 = step_out, s0
        self.stopped_by: str | None = None
        self._p_out = np.concatenate([p, dae.x_nom, dae.z_nom])
        state = {"x": x, "z": z, "d": d}
        #: the run's segments: angles (or times), times, states, algebraics, held values,
        #: run-time outputs at their output points
        self._segs: list[dict[str, np.ndarray]] = []
        last = dict.fromkeys(range(len(self.blocks)), 0)
        prog = Progress(s_end - s0, "integration", exp.progress, crank)
        for _, blk in self.blocks:
            blk.reset()
        if len(dae.z) and start is None:
            state["z"] = self._consistent_algebraics(x, z, p, d, s0, t_cur)
        self._store(np.array([s0]), np.array([t_cur]), state["x"].reshape(-1, 1),
                    state["z"].reshape(-1, 1), state["d"].copy())
        cur = s0
        vals = self._segs[-1]["run"][:, -1]
        self._blocks.call(instants.get(round(s0, 12), []), s0, t_cur, vals,
                          lambda bi: self._history(bi, last), crank, state["d"])
        for bi in instants.get(round(s0, 12), []):
            last[bi] = 0
        fi = 0
        try:
            while cur < s_end - 1e-12 * max(1.0, abs(s_end)):
                while fixed[fi] <= cur + 1e-12 * max(1.0, abs(cur)):
                    fi += 1
                b = fixed[fi]
                due: list[int] = []
                if self.events:
                    nxt = self.events.upcoming(cur, vals, s0, step_out)
                    if nxt and nxt[0][0] < b - 1e-9 * step_out:
                        b = nxt[0][0]
                    due = [j for a, j in nxt if abs(a - b) < 1e-9 * step_out]
                k_lo = math.floor((cur - s0) / step_out + 1e-9) + 1
                k_hi = math.ceil((b - s0) / step_out - 1e-9) - 1
                pts = s0 + step_out * np.arange(k_lo, k_hi + 1)
                pts = pts[(pts > cur + 1e-9 * step_out) & (pts < b - 1e-9 * step_out)]
                grid = np.concatenate([[0.0], (pts - cur) / (b - cur), [1.0]])
                extra = [b - cur, 0.0] if crank else [cur, b - cur]
                d_seg = state["d"].copy()
                self._run_c = None
                xs, zs = self._integrate(grid, state, p, extra, cur, b, t_cur)
                ts = xs[-1] if crank else cur + grid[1:] * (b - cur)
                self._store(cur + grid[1:] * (b - cur), np.asarray(ts).ravel(), xs, zs,
                            d_seg, run_c=self._run_c)
                if self.events:     # the checks the segment passed, before its bounds
                    self._checks(cur, vals, s0, step_out)
                # variable bounds (Variable min/max), solver/bounds.py: the one hook
                check_bounds(self, xs, zs, ts, cur + grid[1:] * (b - cur), d_seg)
                state["x"] = xs[:, -1].copy()
                state["z"] = zs[:, -1].copy() if len(dae.z) else state["z"]
                t_cur = float(np.ravel(ts)[-1])
                cur = b
                vals = self._segs[-1]["run"][:, -1]
                if due:
                    self._apply_events(due, vals, state, t_cur, cur)
                which = instants.get(round(b, 12), [])
                if which:
                    self._blocks.call(which, b, t_cur, vals,
                                      lambda bi: self._history(bi, last), crank, state["d"])
                    for bi in which:
                        last[bi] = len(self._segs) - 1
                prog.update(cur - s0, self.blocks)
                stops = [(n, blk.stop_request) for n, blk in self.blocks if blk.stop_request]
                if stops:
                    self.stopped_by = f"{stops[0][0]}: {stops[0][1]}"
                    break
                self.last_time = t_cur
                if on_segment:
                    on_segment(cur)
        except SimulationError as err:
            prog.close()
            for s_p, xs_p, zs_p in err.partial:  # integrated by the bisection
                ts_p = xs_p[-1] if crank else s_p
                self._store(s_p, np.asarray(ts_p).ravel(), xs_p, zs_p, state["d"].copy(),
                            run=False)
            err.result = self._result(failed=str(err))
            raise
        except KeyboardInterrupt:
            prog.close()
            where = self._where(float(self._segs[-1]["t"][-1]),
                                float(self._segs[-1]["s"][-1]))
            raise SimulationInterrupted(
                f"interrupted by the user (Ctrl-C); results up to {where}",
                self._result(failed="interrupted")) from None
        prog.close(cur - s0)
        #: the state where the run ended, after the events and blocks of that instant
        #: (scaled states x/x_nom with time last in the crank domain, algebraics, held
        #: values, independent variable, time, and the nominal values x_nom that scaled
        #: x): to continue from, or to differentiate
        self.final_state = {"x": state["x"].copy(), "z": state["z"].copy(),
                            "d": state["d"].copy(), "s": cur, "t": t_cur,
                            "x_nom": dae.x_nom.copy()}
        return self._result()

    def _store(self, s: np.ndarray, t: np.ndarray, xs: np.ndarray, zs: np.ndarray,
               d: np.ndarray, run: bool = True, run_c: np.ndarray | None = None) -> None:
        """Keep a segment's points; with `run`, its run-time outputs: those the C
        integrator computed in its loop (`run_c`), else one compiled call here."""
        seg = {"s": s, "t": t, "x": xs, "z": zs, "d": d}
        if run and run_c is not None:
            seg["run"] = run_c
        elif run:
            t_o = _time.perf_counter()
            seg["run"] = self.out_run(xs[:len(self.dae.x)], zs, self._p_out, d, t)
            self.split["outputs"] += _time.perf_counter() - t_o
        self._segs.append(seg)

    def _history(self, bi: int, last: dict[int, int]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angles (or times), times and run-time outputs since block bi's last sample."""
        li = last[bi]
        segs = self._segs
        S = np.concatenate([segs[li]["s"][-1:]] + [g["s"] for g in segs[li + 1:]])
        Tm = np.concatenate([segs[li]["t"][-1:]] + [g["t"] for g in segs[li + 1:]])
        A = np.concatenate([segs[li]["run"][:, -1:]] + [g["run"] for g in segs[li + 1:]],
                           axis=1)
        return S, Tm, A

    def _where(self, t: float, s: float) -> str:
        w = f"t = {t:.6g} s"
        if self.exp.domain == "crank":
            w += f", crank angle = {math.degrees(s):.2f} deg"
        return w

    def _checks(self, cur: float, vals: np.ndarray, s0: float, h: float) -> None:
        """The check-only events the last segment passed (from `cur`, values `vals`).
        One that refuses stops the run there: the stored segment ends at its point."""
        seg = self._segs[-1]
        try:
            self.events.check(cur, vals, s0, h, seg["s"], seg["run"])
        except EventError as exc:
            k = int(np.argmin(np.abs(seg["s"] - exc.angle))) if exc.angle is not None \
                else len(seg["s"]) - 1
            for key in ("s", "t"):
                seg[key] = seg[key][:k + 1]
            for key in ("x", "z", "run"):
                seg[key] = seg[key][:, :k + 1]
            raise SimulationError(
                f"simulation stopped at {self._where(float(seg['t'][k]), float(seg['s'][k]))}"
                f", {exc}") from None

    def _apply_events(self, due: list[int], vals: np.ndarray, state: dict[str, np.ndarray],
                      t: float, s: float) -> None:
        dae = self.dae
        try:
            sets = self.events.apply(due, vals)
        except EventError as exc:
            raise SimulationError(f"simulation stopped at {self._where(t, s)}, "
                                  f"{exc}") from None
        for comp, n, v in sets:
            full = f"{comp.name}.{n}"
            if full in self._x_index:
                k = self._x_index[full]
                state["x"][k] = v / dae.x_nom[k]
            elif full in self.d_index and self.c.flat.vars[full].kind == "held":
                state["d"][self.d_index[full]] = v
            else:
                raise ValueError(f"an event of {comp.name} sets '{n}', which is neither a "
                                 "state nor a held value of the model")

    def _result(self, failed: str | None = None) -> Result:
        """The selected signals on all output points, computed from the stored states
        (one compiled call per segment)."""
        t_o = _time.perf_counter()
        nx = len(self.dae.x)
        chunks = [self.out_all(g["x"][:nx] if nx else g["x"][:0], g["z"], self._p_out,
                               g["d"], g["t"]) for g in self._segs]
        A = np.concatenate(chunks, axis=1) if chunks else np.zeros((len(self.selected), 0))
        S = np.concatenate([g["s"] for g in self._segs])
        T = np.concatenate([g["t"] for g in self._segs])
        self.split["outputs"] += _time.perf_counter() - t_o
        signals = {n: A[i] for i, n in enumerate(self.selected)}
        units = {n: self.dae.units.get(n, "1") for n in signals}
        angle = S if self.exp.domain == "crank" else None
        if angle is None and self.exp.crank and self.exp.crank in signals:
            angle = signals[self.exp.crank]
        return Result(time=T, signals=signals, units=units, angle=angle,
                      descriptions={n: self.dae.descriptions.get(n, "")
                                    for n in signals}, failed=failed,
                      internal=set(self.exp.internal_outputs) & set(signals))


def simulate(compiled: Compiled, exp: Experiment) -> Result:
    return Simulator(compiled, exp).run()


__all__ = ["Simulator", "SimulationError", "SimulationInterrupted", "Experiment",
           "select_outputs", "simulate", "SOLVER_STATS"]
