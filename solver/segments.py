"""One segment of a run: the CVODES/IDAS integrator over a normalised grid, called with
numpy arrays in place, the states it integrates (the dynamic states; the accounting
integrals as quadratures; in the crank domain time as the last state) and their error
test scaling, and the consistent algebraic values at the start. `Simulator`
(simulate.py) cuts the run into segments and calls `_integrate` on each."""

from __future__ import annotations

import dataclasses
import time as _time
from typing import Any

import casadi as ca
import numpy as np

from . import failure
from .dae import DAE
from .errors import SimulationError
from .experiment import Experiment
from .progress import quiet_solver

#: integrator counters summed per run: steps, right-hand-side evaluations, Newton matrix
#: set-ups (Jacobian evaluations and factorisations), Newton iterations
SOLVER_STATS = ("nsteps", "nfevals", "nlinsetups", "nniters")
#: integrator options of every run (on top of the tolerances)
INTEGRATOR_DEFAULTS: dict[str, Any] = {"nonlin_conv_coeff": 0.01}


#: factor on the nominal values of the accounts kept in the Newton system (exact
#: accounts) that takes them out of the error test: their scaled values and errors fall
#: 2^40 below the absolute tolerance (a power of two: no rounding). They are integrated
#: with the states' steps and formula and Newton iteration, so the mass and species
#: meters (linear in the states) balance them to round-off whatever the steps; the energy
#: integrals (the gas's U is not linear in its temperatures) to the integration error of
#: the states. The error test on them bought only steps: at 1000 rpm, 2 bar in CDA the
#: enthalpy integrals of the deactivated cylinders (absolute enthalpies pumped in and
#: out, a small net) set the error test of more steps than any state (2026-12-20).
EXACT_ACCOUNT_SCALE = 2.0 ** 40


def _error_test_scaling(dae: DAE, exp: Experiment) -> DAE:
    """The DAE as the integrator scales it: the exact accounts out of the error test
    unless exp.quad_error_control asks for the accounts in it."""
    if exp.quad_error_control or not dae.exact:
        return dae
    nom = np.array([v * EXACT_ACCOUNT_SCALE if n in dae.exact else v
                    for n, v in zip(dae.x, dae.x_nom)], dtype=float)
    return dataclasses.replace(dae, x_nom=nom)


class SegmentIntegration:
    """The integrator side of `Simulator`: its integrators (one per output grid), a
    segment's integration and the start's algebraic values. Uses the simulator's dae,
    exp, f, f_sx, plugin, dyn, quad, peer, split, solver_stats and integrator_options."""

    dae: DAE
    exp: Experiment
    f: Any
    f_sx: Any
    plugin: str
    dyn: list[int]
    quad: list[int]
    peer: Any
    split: dict[str, float]
    solver_stats: dict[str, int]
    integrator_options: dict[str, Any]
    _integrators: dict[tuple[float, ...], ca.Function]
    #: the C integrator (experiment.solver cvode_c, solver/cvode_c.py), or None
    cvode_c: Any = None
    #: the run-time outputs of the segment just integrated by it (else None)
    _run_c: np.ndarray | None = None
    _p_out: np.ndarray

    # -- integrators ----------------------------------------------------------------
    def integrator(self, grid: np.ndarray) -> ca.Function:
        key = tuple(np.round(grid, 12))
        I = self._integrators.get(key)
        if I is None:
            opts: dict[str, Any] = {"reltol": self.exp.rtol, "abstol": self.exp.atol,
                                    "max_num_steps": self.exp.max_num_steps,
                                    "quad_err_con": bool(self.exp.quad_error_control),
                                    **INTEGRATOR_DEFAULTS, **self.integrator_options}
            if self.plugin == "idas":
                opts["calc_ic"] = True
                opts.pop("nonlin_conv_coeff", None)
            # the C path (cvode_c) bisects a failure with CasADi's CVODES
            plugin = "cvodes" if self.plugin == "cvode_c" else self.plugin
            I = ca.integrator("segment", plugin, self.f, 0.0, list(grid[1:]), opts)
            if len(self._integrators) > 64:
                self._integrators.pop(next(iter(self._integrators)))
            self._integrators[key] = I
        return I

    def _consistent_algebraics(self, x: np.ndarray, z: np.ndarray, p: np.ndarray,
                               d: np.ndarray, s0: float, t0: float) -> np.ndarray:
        """Solve the algebraic equations at the start (Newton, then KINSOL with a line
        search) from the start values, before IDAS takes over."""
        dae, crank = self.dae, self.exp.domain == "crank"
        zs = ca.MX.sym("z", len(dae.z))
        extra = [1.0, 0.0] if crank else [t0, 1.0]
        pp = np.concatenate([p, d, extra, dae.x_nom, dae.z_nom])
        G = ca.Function("G", [zs], [self.f_sx(0.0, self._dyn_part(x), zs, pp,
                                                ca.DM(0, 1))[1]])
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

    def _call(self, I: ca.Function, x0: np.ndarray, z0: np.ndarray, pp: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One integrator call with numpy arrays in place: (xf, qf, zf) as rows x points."""
        n = I.sparsity_out(I.index_out("xf")).size2()
        nxd = I.sparsity_out(I.index_out("xf")).size1()
        nq = I.sparsity_out(I.index_out("qf")).size1()
        nz = I.sparsity_out(I.index_out("zf")).size1()
        xf, qf, zf = np.empty(nxd * n), np.empty(nq * n), np.empty(nz * n)
        buf, ev = I.buffer()
        args = {"x0": x0, "z0": z0, "p": pp}
        for k, a in args.items():
            i = I.index_in(k)
            need = I.sparsity_in(i).nnz()
            a = np.ascontiguousarray(a, dtype=float)
            if a.size != need:          # a model without dynamic states: a dummy state
                a = np.zeros(need)
            args[k] = a
            buf.set_arg(i, memoryview(a))
        for k, a in (("xf", xf), ("qf", qf), ("zf", zf)):
            buf.set_res(I.index_out(k), memoryview(a))
        ev()
        if buf.ret() != 0:
            I(x0=x0, z0=z0, p=pp)          # raises the integrator's own message
            raise RuntimeError("integrator failure")
        st = buf.stats()
        for k_ in SOLVER_STATS:
            self.solver_stats[k_] += int(st.get(k_, 0))
        return xf.reshape(n, nxd).T, qf.reshape(n, nq).T, zf.reshape(n, nz).T

    def _integrate(self, grid: np.ndarray, state: dict[str, np.ndarray], p: np.ndarray,
                   extra: list[float], cur: float, b: float, t_cur: float
                   ) -> tuple[np.ndarray, np.ndarray]:
        pp = np.concatenate([p, state["d"], extra, self.dae.x_nom, self.dae.z_nom])
        t_i = _time.perf_counter()
        try:
            with quiet_solver():
                if self.peer is not None:
                    xd, qf, zf = self.peer.integrate(grid, self._dyn_part(state["x"]),
                                                     state["z"], pp)
                elif self.cvode_c is not None:
                    # the run-time outputs at the output points too, in the same C call
                    run = (state["x"][self.quad], self._p_out, state["d"], extra)
                    xd, qf, st, self._run_c = self.cvode_c.integrate(
                        grid, self._dyn_part(state["x"]), pp, run)
                    zf = np.zeros((0, xd.shape[1]))
                    for k_, v_ in st.items():
                        self.solver_stats[k_] += v_
                else:
                    I = self.integrator(grid)
                    xd, qf, zf = self._call(I, self._dyn_part(state["x"]), state["z"], pp)
        except RuntimeError as exc:
            if self.interrupted():
                raise KeyboardInterrupt from None   # Ctrl-C, not a solver failure
            raise failure.locate(self, state, p, cur, b, t_cur, exc) from None
        self.split["integration"] += _time.perf_counter() - t_i
        xs = self._full_states(state["x"], xd, qf)
        zs = zf if len(state["z"]) else np.zeros((0, xs.shape[1]))
        if not np.all(np.isfinite(xs)):
            raise failure.locate(self, state, p, cur, b, t_cur,
                                 RuntimeError("non-finite state"))
        return xs, zs

    def _dyn_part(self, xfull: np.ndarray) -> np.ndarray:
        """The integrator's states: the full vector without the quadratures."""
        nx = len(self.dae.x)
        if nx == 0:
            return xfull
        return np.concatenate([xfull[self.dyn], xfull[nx:]])

    def _full_states(self, xfull: np.ndarray, xd: np.ndarray, qf: np.ndarray) -> np.ndarray:
        """All states at the grid points: dynamic states and time from xd, quadratures
        as their start value plus qf."""
        nx, nd = len(self.dae.x), len(self.dyn)
        n = xd.shape[1] if xd.ndim == 2 else 1
        xd = xd.reshape(-1, n)
        if nx == 0:
            return xd
        xs = np.empty((len(xfull), n))
        xs[self.dyn] = xd[:nd]
        xs[nx:] = xd[nd:]
        if self.quad:
            xs[self.quad] = xfull[self.quad][:, None] + qf.reshape(len(self.quad), n)
        return xs
