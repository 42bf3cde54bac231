"""Integration of a compiled model, with sampled blocks between integrator calls.

The run is cut into segments at the sample instants of the sampled blocks (a time, or a
crank angle); each segment is one call of a CVODES/IDAS integrator over a normalised
grid, so the right-hand side stays compiled CasADi and no zero-crossing events are used
(`casadi-notes.md`: cvodes/idas events gave silently wrong results as a sample clock).
Sample instants at crank angles are exact because, in the crank domain, the independent
variable of the integrator is the crank angle itself and time is a state.

Between segments the blocks are called in netlist order with their inputs at the instant
and buffers of them over the interval just finished; their outputs are held (zero-order
hold) as inputs `d` of the DAE until their next sample.
"""

from __future__ import annotations

import fnmatch
import math
import sys
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from cdasys.components.base import SampledBlock, TableOutput

from .bounds import check_bounds
from .dae import compile_functions, segment_functions
from .pipeline import Compiled
from .results import Result


class SimulationError(RuntimeError):
    """The integrator failed. `result` holds everything computed before the failure."""

    def __init__(self, message: str, result: Result | None = None):
        super().__init__(message)
        self.result = result


@dataclass
class Experiment:
    """How to run a model. Times in s, angles in rad (SI), as everywhere inside."""

    start_time: float = 0.0
    stop_time: float | None = 1.0
    output_interval: float | None = None
    rtol: float = 1e-6
    atol: float = 1e-8
    solver: str = "auto"         # auto | cvodes | idas
    compiled: bool = False
    domain: str = "time"         # time | crank
    crank: str | None = None     # the crank angle variable, e.g. "crank.phi"
    stop_angle: float | None = None
    output_angle: float | None = None
    max_num_steps: int = 200000
    outputs: list[str] = field(default_factory=lambda: ["*"])
    progress: bool = True

    def validate(self) -> None:
        if self.domain not in ("time", "crank"):
            raise ValueError(f"experiment.domain must be time or crank, not {self.domain}")
        if self.domain == "crank":
            if not self.crank:
                raise ValueError("experiment.crank must name the crank angle variable "
                                 "(e.g. crank.phi) in the crank domain")
            if self.stop_angle is None:
                raise ValueError("give experiment.cycles or experiment.stop_angle in the "
                                 "crank domain")
        elif self.stop_time is None or self.stop_time <= self.start_time:
            raise ValueError("experiment.stop_time must be after start_time")


def select_outputs(names: list[str], patterns: list[str]) -> list[str]:
    sel: list[str] = []
    for pat in patterns:
        hits = [n for n in names if fnmatch.fnmatchcase(n, pat)]
        sel += [h for h in hits if h not in sel]
    return sel


class Progress:
    """A one-line progress bar on stderr, shown once a run has taken a second."""

    def __init__(self, total: float, label: str, enabled: bool = True):
        self.total, self.label, self.enabled = total, label, enabled and sys.stderr.isatty()
        self.t0 = _time.perf_counter()
        self.shown = False

    def update(self, done: float) -> None:
        if not self.enabled:
            return
        el = _time.perf_counter() - self.t0
        if el < 1.0:
            return
        frac = min(1.0, max(0.0, done / self.total)) if self.total > 0 else 1.0
        n = int(30 * frac)
        sys.stderr.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] {100 * frac:5.1f}% "
                         f"{el:6.1f} s")
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


class Simulator:
    """Holds the segment functions and integrators of one compiled model."""

    def __init__(self, compiled: Compiled, exp: Experiment):
        exp.validate()
        self.c = compiled
        self.dae = dae = compiled.dae
        self.exp = exp
        self.blocks: list[tuple[str, SampledBlock]] = [
            (n, b) for n, b in compiled.flat.blocks.items()]  # type: ignore[attr-defined]
        wanted = select_outputs(dae.names, exp.outputs)
        for _, b in self.blocks:
            for k in b.port_decls():
                n = f"{b.name}.{k}"
                for cand in (n, f"{n}[1]"):
                    if cand in dae.names:
                        base = n if cand == n else None
                        names = [cand] if base else [m for m in dae.names
                                                     if m.startswith(n + "[")]
                        wanted += [m for m in names if m not in wanted]
        if exp.domain == "crank" and exp.crank not in wanted:
            wanted.append(exp.crank)  # type: ignore[arg-type]
        self._setup_events()
        for comp, ev, _ in self.events:
            for n in ev.needs:
                full = f"{comp.name}.{n}"
                names = [full] if full in dae.names else [m for m in dae.names
                                                          if m.startswith(full + "[")]
                wanted += [m for m in names if m not in wanted]
        self.out_names = wanted
        self._event_indices()
        self._x_index = {n: i for i, n in enumerate(dae.x)}
        t0 = _time.perf_counter()
        f, out, key = segment_functions(dae, wanted, exp.domain, exp.crank)
        self.build_time = _time.perf_counter() - t0
        self.cached = None
        self.compile_time = 0.0
        if exp.compiled:
            t0 = _time.perf_counter()
            f, out, self.cached = compile_functions(f, out, key)
            self.compile_time = _time.perf_counter() - t0
        self.f, self.out, self.key = f, out, key
        from .dae import split_quadratures
        self.dyn, self.quad = split_quadratures(
            dae, exp.crank if exp.domain == "crank" else None)
        self._integrators: dict[tuple[float, ...], ca.Function] = {}
        #: extra options of the CasADi integrator (e.g. {"linear_solver": "csparse"})
        self.integrator_options: dict[str, Any] = {}
        self._out_maps: dict[int, ca.Function] = {}
        self.run_time = 0.0
        self.split: dict[str, float] = {}
        self.plugin = exp.solver if exp.solver != "auto" else ("cvodes" if dae.is_ode
                                                                 else "idas")
        if self.plugin == "cvodes" and not dae.is_ode:
            raise ValueError("the model has algebraic loops left as algebraic variables "
                             f"({', '.join(dae.z[:4])}): use solver idas or auto")
        self.d_index = {n: i for i, n in enumerate(dae.d)}

    # -- integrators ----------------------------------------------------------------
    def integrator(self, grid: np.ndarray) -> ca.Function:
        key = tuple(np.round(grid, 12))
        I = self._integrators.get(key)
        if I is None:
            opts: dict[str, Any] = {"reltol": self.exp.rtol, "abstol": self.exp.atol,
                                    "max_num_steps": self.exp.max_num_steps,
                                    # accounts (quadratures) accurate like the states
                                    "quad_err_con": True,
                                    **self.integrator_options}
            if self.plugin == "idas":
                opts["calc_ic"] = True
            I = ca.integrator("segment", self.plugin, self.f, 0.0, list(grid[1:]), opts)
            if len(self._integrators) > 64:
                self._integrators.pop(next(iter(self._integrators)))
            self._integrators[key] = I
        return I

    def out_map(self, n: int) -> ca.Function:
        m = self._out_maps.get(n)
        if m is None:
            # called numerically, a Map of an external function is about 8x slower than
            # the same Map inside an MX Function (measured: 510 ms against 64 ms for
            # 1440 points of the CDA model): wrap it
            ins = [ca.MX.sym(self.out.name_in(i), self.out.sparsity_in(i).size1(),
                             n if i in (0, 1, 4) else 1) for i in range(self.out.n_in())]
            m = ca.Function(f"out_map{n}", ins, [self.out.map(n)(*ins)])
            self._out_maps[n] = m
        return m

    # -- the run --------------------------------------------------------------------
    def run(self, on_segment: Callable[[float], None] | None = None) -> Result:
        """Integrate from start to stop; blocks and events between segments. The wall
        time of the run (without building and compiling) is kept in `run_time`."""
        t_wall = _time.perf_counter()
        self.split = {"outputs": 0.0, "sampled blocks": 0.0}
        try:
            return self._run(on_segment)
        finally:
            self.run_time = _time.perf_counter() - t_wall
            self.split["integration and events"] = self.run_time - sum(self.split.values())

    def _run(self, on_segment: Callable[[float], None] | None = None) -> Result:
        dae, exp = self.dae, self.exp
        crank = exp.domain == "crank"
        nx_ = len(dae.x)
        p = dae.p0.copy()
        d = dae.d0.copy()
        x = (dae.x0 / dae.x_nom).copy() if nx_ else np.zeros(1)
        z = (dae.z0 / dae.z_nom).copy() if len(dae.z) else np.zeros(0)
        if crank:
            k = dae.x.index(exp.crank)  # type: ignore[arg-type]
            s0 = float(dae.x0[k])
            s_end = float(exp.stop_angle)  # type: ignore[arg-type]
            x = np.concatenate([x, [exp.start_time]])
            step_out = exp.output_angle or math.radians(1.0)
        else:
            s0, s_end = exp.start_time, float(exp.stop_time)  # type: ignore[arg-type]
            step_out = exp.output_interval or (s_end - s0) / 500.0
        # sample instants of the blocks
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
        events: set[float] = set()
        if not crank:
            for comp in self.c.components.values():
                events.update(round(float(te), 12) for te in comp.time_events())
        fixed = sorted(s_ for s_ in set(instants) | events if s0 < s_ < s_end)
        fixed.append(s_end)
        self.step_out = step_out
        self.s0 = s0
        self.stopped_by: str | None = None
        p_out = np.concatenate([p, dae.x_nom, dae.z_nom])
        res_res: list[np.ndarray] = []
        res_s: list[np.ndarray] = []
        res_t: list[np.ndarray] = []
        state = {"x": x, "z": z, "d": d}
        last_sample = {bi: 0 for bi in range(len(self.blocks))}
        prog = Progress(s_end - s0, "simulating", exp.progress)
        for _, blk in self.blocks:
            blk.reset()

        def outputs_at(xs: np.ndarray, zs: np.ndarray, ts: np.ndarray, dd: np.ndarray
                       ) -> np.ndarray:
            t_o = _time.perf_counter()
            n = xs.shape[1]
            m = self.out_map(n)
            v = m(xs[:nx_], zs if len(dae.z) else np.zeros((0, n)), p_out, dd, ts).full()
            self.split["outputs"] += _time.perf_counter() - t_o
            return v

        if len(dae.z):
            state["z"] = self._consistent_algebraics(x, z, p, d, s0, exp.start_time)
        t_first = np.array([exp.start_time])
        v0 = outputs_at(state["x"].reshape(-1, 1), state["z"].reshape(-1, 1), t_first, d)
        res_res.append(v0)
        res_s.append(np.array([s0]))
        res_t.append(t_first)
        cur, t_cur = s0, exp.start_time
        vals = v0[:, -1]
        self._call_blocks(instants.get(round(s0, 12), []), s0, t_cur, vals, res_res, res_s,
                          res_t, last_sample, state)
        fi = 0
        try:
            while cur < s_end - 1e-12 * max(1.0, abs(s_end)):
                while fixed[fi] <= cur + 1e-12 * max(1.0, abs(cur)):
                    fi += 1
                b = fixed[fi]
                due: list[int] = []
                if self.events:
                    nxt = self._next_events(cur, vals)
                    if nxt and nxt[0][0] < b - 1e-9 * step_out:
                        b = nxt[0][0]
                    due = [j for a, j in nxt if abs(a - b) < 1e-9 * step_out]
                k_lo = math.floor((cur - s0) / step_out + 1e-9) + 1
                k_hi = math.ceil((b - s0) / step_out - 1e-9) - 1
                pts = s0 + step_out * np.arange(k_lo, k_hi + 1)
                pts = pts[(pts > cur + 1e-9 * step_out) & (pts < b - 1e-9 * step_out)]
                grid = np.concatenate([[0.0], (pts - cur) / (b - cur), [1.0]])
                extra = [b - cur, 0.0] if crank else [cur, b - cur]
                xs, zs = self._integrate(grid, state, p, extra, cur, b, t_cur)
                ts = xs[-1] if crank else cur + grid[1:] * (b - cur)
                # variable bounds (Variable min/max), solver/bounds.py: the one hook
                check_bounds(self, xs, zs, ts, cur + grid[1:] * (b - cur), state["d"])
                outv = outputs_at(xs, zs, ts, state["d"])
                res_res.append(outv)
                res_s.append(cur + grid[1:] * (b - cur))
                res_t.append(np.asarray(ts).ravel())
                state["x"] = xs[:, -1].copy()
                state["z"] = zs[:, -1].copy() if len(dae.z) else state["z"]
                t_cur = float(np.ravel(ts)[-1])
                cur = b
                vals = outv[:, -1]
                if due:
                    self._apply_events(due, vals, state)
                self._call_blocks(instants.get(round(b, 12), []), b, t_cur, vals,
                                  res_res, res_s, res_t, last_sample, state)
                prog.update(cur - s0)
                stops = [(n, blk.stop_request) for n, blk in self.blocks if blk.stop_request]
                if stops:
                    self.stopped_by = f"{stops[0][0]}: {stops[0][1]}"
                    break
                if on_segment:
                    on_segment(cur)
        except SimulationError as err:
            prog.close()
            err.result = self._result(res_res, res_s, res_t, failed=str(err))
            raise
        except KeyboardInterrupt:
            prog.close()
            raise SimulationError(f"interrupted at {self._where(t_cur, cur)}",
                                  self._result(res_res, res_s, res_t,
                                               failed="interrupted")) from None
        prog.close()
        #: the state where the run ended, after the events and blocks of that instant
        #: (scaled states x/x_nom with time last in the crank domain, algebraics, held
        #: values, independent variable, time): to continue from, or to differentiate
        self.final_state = {"x": state["x"].copy(), "z": state["z"].copy(),
                            "d": state["d"].copy(), "s": cur, "t": t_cur}
        return self._result(res_res, res_s, res_t)

    def _where(self, t: float, s: float) -> str:
        w = f"t = {t:.6g} s"
        if self.exp.domain == "crank":
            w += f", crank angle = {math.degrees(s):.2f} deg"
        return w

    # -- component events (crank domain) ----------------------------------------------
    def _setup_events(self) -> None:
        self.events: list[tuple[Any, Any, dict[str, Any]]] = []
        for path, comp in self.c.components.items():
            for ev in comp.crank_events():
                if self.exp.domain != "crank":
                    raise ValueError(f"{path} has crank-angle events ({ev.name}): run it "
                                     "with experiment.domain: crank")
                self.events.append((comp, ev, {}))
        return None

    def _event_indices(self) -> None:
        """Map each event's needed names and the states it sets to indices."""
        idx = {n: i for i, n in enumerate(self.out_names)}
        for comp, ev, need_idx in self.events:
            for n in ev.needs:
                full = f"{comp.name}.{n}"
                names = [full] if full in idx else [m for m in self.out_names
                                                    if m.startswith(full + "[")]
                if not names:
                    raise ValueError(f"event {ev.name} of {comp.name} reads '{n}', which "
                                     "is not a variable of the model")
                need_idx[n] = idx[names[0]] if len(names) == 1 else [idx[m] for m in names]

    def _values(self, need_idx: dict[str, Any], vals: np.ndarray) -> dict[str, Any]:
        return {n: (float(vals[i]) if isinstance(i, int) else vals[i].copy())
                for n, i in need_idx.items()}

    def _next_events(self, cur: float, vals: np.ndarray) -> list[tuple[float, int]]:
        """(angle, event index) of each event's next occurrence after `cur`, on the grid."""
        out = []
        h = self.step_out
        for j, (_comp, ev, need_idx) in enumerate(self.events):
            a = float(ev.angle(self._values(need_idx, vals)))
            per = ev.period
            k = math.floor((cur - a) / per) + 1
            cand = a + k * per
            q = self.s0 + h * round((cand - self.s0) / h)
            if q <= cur + 1e-9 * h:
                q = self.s0 + h * round((cand + per - self.s0) / h)
            out.append((q, j))
        out.sort()
        return out

    def _apply_events(self, due: list[int], vals: np.ndarray,
                      state: dict[str, np.ndarray]) -> None:
        dae = self.dae
        for j in due:
            comp, ev, need_idx = self.events[j]
            new = ev.action(self._values(need_idx, vals)) or {}
            for n, v in new.items():
                full = f"{comp.name}.{n}"
                if full in self._x_index:
                    k = self._x_index[full]
                    state["x"][k] = float(v) / dae.x_nom[k]
                elif full in self.d_index and self.c.flat.vars[full].kind == "held":
                    state["d"][self.d_index[full]] = float(v)
                else:
                    raise ValueError(f"event {ev.name} of {comp.name} sets '{n}', which is "
                                     "neither a state nor a held value of the model")

    def _consistent_algebraics(self, x: np.ndarray, z: np.ndarray, p: np.ndarray,
                               d: np.ndarray, s0: float, t0: float) -> np.ndarray:
        """Solve the algebraic equations at the start (Newton, then KINSOL with a line
        search) from the start values, before IDAS takes over."""
        dae, crank = self.dae, self.exp.domain == "crank"
        zs = ca.MX.sym("z", len(dae.z))
        extra = [1.0, 0.0] if crank else [t0, 1.0]
        pp = np.concatenate([p, d, extra, dae.x_nom, dae.z_nom])
        G = ca.Function("G", [zs], [self.f(0.0, self._dyn_part(x), zs, pp, ca.DM(0, 1))[1]])
        for plugin, opts in (("newton", {"max_iter": 500}),
                             ("kinsol", {"strategy": "linesearch", "max_iter": 500})):
            try:
                rf = ca.rootfinder("init", plugin, G, {**opts, "error_on_fail": True})
                zsol = np.array(rf(z)).ravel()
                if np.all(np.isfinite(zsol)):
                    return zsol
            except RuntimeError:
                continue
        names = ", ".join(dae.z[:5])
        raise SimulationError(
            f"simulation failed at t = {t0:g} s: no consistent initial values of the "
            f"algebraic loop variables {names} from their start values (give the "
            "components start values nearer the solution)",
            None) from None

    def _integrate(self, grid: np.ndarray, state: dict[str, np.ndarray], p: np.ndarray,
                   extra: list[float], cur: float, b: float, t_cur: float
                   ) -> tuple[np.ndarray, np.ndarray]:
        I = self.integrator(grid)
        pp = np.concatenate([p, state["d"], extra, self.dae.x_nom, self.dae.z_nom])
        try:
            r = I(x0=self._dyn_part(state["x"]), z0=state["z"], p=pp)
        except RuntimeError as exc:
            raise self._failure(state, p, cur, b, t_cur, exc) from None
        xs = self._full_states(state["x"], r)
        zs = (r["zf"].full().reshape(len(state["z"]), -1) if len(state["z"])
              else np.zeros((0, xs.shape[1])))
        if not np.all(np.isfinite(xs)):
            raise self._failure(state, p, cur, b, t_cur, RuntimeError("non-finite state"))
        return xs, zs

    def _dyn_part(self, xfull: np.ndarray) -> np.ndarray:
        """The integrator's states: the full vector without the quadratures."""
        nx = len(self.dae.x)
        if nx == 0:
            return xfull
        return np.concatenate([xfull[self.dyn], xfull[nx:]])

    def _full_states(self, xfull: np.ndarray, r: dict[str, Any]) -> np.ndarray:
        """All states at the grid points from an integrator result: dynamic states and
        time from xf, quadratures as their start value plus qf."""
        nx, nd = len(self.dae.x), len(self.dyn)
        xd = r["xf"].full()
        n = xd.shape[1] if xd.ndim == 2 else 1
        xd = xd.reshape(-1, n)
        if nx == 0:
            return xd
        xs = np.empty((len(xfull), n))
        xs[self.dyn] = xd[:nd]
        xs[nx:] = xd[nd:]
        if self.quad:
            qf = r["qf"].full().reshape(len(self.quad), n)
            xs[self.quad] = xfull[self.quad][:, None] + qf
        return xs

    def _failure(self, state: dict[str, np.ndarray], p: np.ndarray, cur: float, b: float,
                 t_cur: float, exc: Exception) -> SimulationError:
        """Find where in (cur, b) the integration fails, by bisection, and name it."""
        dae, crank = self.dae, self.exp.domain == "crank"
        lo, hi = cur, b
        x, z = state["x"].copy(), state["z"].copy()
        t_lo = t_cur
        for _ in range(10):
            mid = 0.5 * (lo + hi)
            I = self.integrator(np.array([0.0, 1.0]))
            extra = [mid - lo, 0.0] if crank else [lo, mid - lo]
            try:
                r = I(x0=self._dyn_part(x), z0=z, p=np.concatenate([p, state["d"], extra,
                                                                     dae.x_nom, dae.z_nom]))
                xm = self._full_states(x, r)[:, -1]
                if not np.all(np.isfinite(xm)):
                    raise RuntimeError("non-finite")
                x, z = xm, np.array(r["zf"]).ravel()
                t_lo = float(xm[-1]) if crank else mid
                lo = mid
            except RuntimeError:
                hi = mid
        where = f"t = {t_lo:.6g} s"
        if crank:
            where += f", crank angle = {math.degrees(lo):.2f} deg"
        else:
            ang = self._angle_of(x)
            if ang is not None:
                where += f", crank angle = {ang:.2f} deg"
        culprit = self._culprit(x, z, p, state["d"], t_lo, lo, hi)
        msg = str(exc).strip().splitlines()
        reason = next((m for m in reversed(msg) if "CV_" in m or "IDA_" in m or "error" in
                       m.lower()), msg[-1] if msg else "integrator failure")
        return SimulationError(f"simulation failed at {where}: {reason.strip()[:200]}"
                               + (f"; {culprit}" if culprit else ""))

    def _angle_of(self, x: np.ndarray) -> float | None:
        if self.exp.crank and self.exp.crank in self.dae.x:
            k = self.dae.x.index(self.exp.crank)
            return math.degrees(float(x[k] * self.dae.x_nom[k]))
        return None

    def _culprit(self, x: np.ndarray, z: np.ndarray, p: np.ndarray, d: np.ndarray,
                 t: float, lo: float, hi: float) -> str:
        dae = self.dae
        try:
            extra = [hi - lo, 0.0] if self.exp.domain == "crank" else [lo, hi - lo]
            r = self.f(0.0, self._dyn_part(x), z,
                       np.concatenate([p, d, extra, dae.x_nom, dae.z_nom]), [])
            dx = np.zeros(len(dae.x))
            dx[self.dyn] = np.array(r[0]).ravel()[:len(self.dyn)]
            if self.quad:
                dx[self.quad] = np.array(r[2]).ravel()
            xs = x[:len(dae.x)] * dae.x_nom
        except RuntimeError:
            return ""
        bad = [i for i in range(len(dx)) if not np.isfinite(dx[i])]
        if bad:
            n = dae.x[bad[0]]
            comp = n.rsplit(".", 1)[0]
            return f"the derivative of {n} is not finite (component {comp})"
        if len(dx):
            i = int(np.argmax(np.abs(dx)))
            n = dae.x[i]
            comp = n.rsplit(".", 1)[0]
            return (f"fastest-changing state {n} = {xs[i]:.6g} {dae.units.get(n, '')} "
                    f"(component {comp})")
        return ""

    def _call_blocks(self, which: list[int], s: float, t: float, vals: np.ndarray,
                     res_res: list[np.ndarray], res_s: list[np.ndarray],
                     res_t: list[np.ndarray], last: dict[int, int],
                     state: dict[str, np.ndarray]) -> None:
        if not which:
            return
        idx = {n: i for i, n in enumerate(self.out_names)}
        crank = self.exp.domain == "crank"
        for bi in which:
            name, blk = self.blocks[bi]
            inputs: dict[str, Any] = {}
            buffers: dict[str, np.ndarray] = {}
            li = last[bi]  # the chunk that ends at this block's previous sample
            S = np.concatenate([res_s[li][-1:]] + res_s[li + 1:])
            Tm = np.concatenate([res_t[li][-1:]] + res_t[li + 1:])
            A = np.concatenate([res_res[li][:, -1:]] + res_res[li + 1:], axis=1)
            buffers["t"] = Tm
            if crank:
                buffers["angle"] = S
            for k, decl in blk.port_decls().items():
                if decl.kind != "real input":
                    continue
                pn = f"{name}.{k}"
                names = [pn] if pn in idx else [m for m in self.out_names
                                               if m.startswith(pn + "[")]
                if not names:
                    continue
                rows = [idx[m] for m in names]
                inputs[k] = float(vals[rows[0]]) if len(rows) == 1 else vals[rows].copy()
                buffers[k] = A[rows[0]] if len(rows) == 1 else A[rows]
            blk.now = {"t": t, "angle": s if crank else None}  # type: ignore[attr-defined]
            t_b = _time.perf_counter()
            outs = blk.update(t, inputs, buffers) or {}
            self.split["sampled blocks"] += _time.perf_counter() - t_b
            for k, v in outs.items():
                decl = blk.declarations.get(k)
                pn = f"{name}.{k}"
                if isinstance(decl, TableOutput):
                    targets = self.c.flat.tables.get(pn, [])
                    arr = np.ravel(np.asarray(v, dtype=float))
                    n_t = len(targets)
                    if n_t and len(arr) * (n_t // max(len(arr), 1)) != n_t:
                        raise ValueError(f"{pn}: table of {len(arr)} values for inputs of "
                                         f"{n_t}")
                    for j, tn in enumerate(targets):
                        state["d"][self.d_index[tn]] = arr[j % len(arr)]
                    continue
                names = self.c.flat.discrete.get(pn)
                if names is None:
                    raise ValueError(f"sampled block {name} returned '{k}', which is not "
                                     "one of its outputs")
                arr = np.ravel(np.asarray(v, dtype=float))
                for j, n in enumerate(names):
                    state["d"][self.d_index[n]] = arr[min(j, len(arr) - 1)]
            last[bi] = len(res_res) - 1

    def _result(self, res_res: list[np.ndarray], res_s: list[np.ndarray],
                res_t: list[np.ndarray], failed: str | None = None) -> Result:
        A = np.concatenate(res_res, axis=1)
        S = np.concatenate(res_s)
        T = np.concatenate(res_t)
        signals = {n: A[i] for i, n in enumerate(self.out_names)}
        units = {n: self.dae.units.get(n, "1") for n in self.out_names}
        angle = S if self.exp.domain == "crank" else None
        if angle is None and self.exp.crank and self.exp.crank in signals:
            angle = signals[self.exp.crank]
        return Result(time=T, signals=signals, units=units, angle=angle,
                      descriptions={n: self.dae.descriptions.get(n, "")
                                    for n in self.out_names}, failed=failed)


def simulate(compiled: Compiled, exp: Experiment) -> Result:
    return Simulator(compiled, exp).run()
