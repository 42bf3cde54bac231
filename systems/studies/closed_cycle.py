"""The closed part of one cylinder's cycle, from intake closing (IVC) to exhaust opening
(EVO), as a model of its own: the model of the combustion calibration.

It is the engine's own `Cylinder` component (the same equations, the same flame model)
with its valve ports capped, turned at the operating point's constant speed from the
state at IVC: pressure, trapped mass and its composition (fuel vapour, burned gas).
Nothing before the spark depends on the four flame multipliers, so the part from IVC to
the spark is run once per operating point; the part from the spark to EVO is one CasADi
integrator call whose parameters are the multipliers, so that

- a run for other multipliers is one integrator call (about 10 ms), and
- the derivatives of the pressure trace with respect to the multipliers come from
  CVODES forward sensitivities (`ClosedCycle.trace_and_jacobian`), not finite
  differences.

The zones are not merged before EVO here (the engine merges them at theta_merge = 120
deg; the merge changes the pressure by less than 0.02 bar at 1000 rpm, 2 bar), and the
speed is constant (the engine's crank speed varies by about 1 % over a cycle).
Angles are local: 0 at the cylinder's firing TDC, IVC negative (e.g. -150 deg).
"""

from __future__ import annotations

import hashlib
import json
import math
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from cdasys.components.engine import geometry as geo
from cdasys.components.fluid.media import medium

#: the four multipliers of the SI turbulent flame model (paper Eqs. 1-7), in this order
MULTIPLIERS = ("C_DE", "C_FKG", "C_TFS", "C_TLS")
#: the multipliers that vary from cycle to cycle (kernel growth and turbulent flame
#: speed: turbulence near the plug, Heywood 1988 Sec. 9.4), log-normally with one sigma
CCV_VARIED = (1, 2)


def ccv_nodes(sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Factors on the multipliers and weights of a cubature of the cycle-to-cycle
    distribution C_j exp(sigma N_j), j in CCV_VARIED (N_j independent standard normal):
    the symmetric 4-point rule (+-sqrt(2) on each axis, weights 1/4), exact for the
    mean of polynomials of degree 3 in (N_1, N_2). sigma = 0: one node, the cycle itself."""
    if sigma <= 0:
        return np.ones((1, len(MULTIPLIERS))), np.ones(1)
    f = np.ones((4, len(MULTIPLIERS)))
    a = math.sqrt(2.0) * sigma
    for k, (j, sgn) in enumerate([(CCV_VARIED[0], 1), (CCV_VARIED[0], -1),
                                  (CCV_VARIED[1], 1), (CCV_VARIED[1], -1)]):
        f[k, j] = math.exp(sgn * a)
    return f, np.full(4, 0.25)


@dataclass
class ClosedCycleSpec:
    """What the closed cycle of one operating point needs (SI units; angles in rad,
    local). Small and picklable: it is what a worker process or a Dask worker gets."""

    name: str
    bore: float
    stroke: float
    rod: float
    cr: float
    speed: float            # rad/s
    spark: float            # spark advance, rad before firing TDC
    ivc: float              # rad, local, in (-2 pi, 0)
    evo: float              # rad, local, in (0, pi)
    p_ivc: float            # Pa
    trapped_mass: float     # kg
    fuel_fraction: float    # fuel vapour / trapped mass
    burned_fraction: float  # burned gas (residual and EGR) / trapped mass
    T_wall: float = 450.0   # K
    medium: str = "engine_gas"
    params: dict[str, float] = field(default_factory=dict)  # other Cylinder parameters, SI
    step: float = math.radians(0.5)
    rtol: float = 1e-7
    atol: float = 1e-9

    def key(self) -> str:
        return hashlib.sha256(json.dumps(asdict(self), sort_keys=True).encode()
                              ).hexdigest()[:16]

    def angles(self) -> tuple[np.ndarray, np.ndarray]:
        """The output angles (rad, local) from IVC to the spark (inclusive) and from
        the spark to EVO (the part that depends on the multipliers), on the 0.5 deg grid
        that starts at IVC; spark and EVO are moved to that grid."""
        h = self.step
        k_sp = round((-self.spark - self.ivc) / h)
        k_evo = math.floor((self.evo - self.ivc) / h + 1e-9)
        if not 0 < k_sp < k_evo:
            raise ValueError(f"{self.name}: the spark ({-math.degrees(self.spark):.1f} deg) "
                             f"is not between IVC ({math.degrees(self.ivc):.1f} deg) and "
                             f"EVO ({math.degrees(self.evo):.1f} deg)")
        k = np.arange(k_evo + 1)
        th = self.ivc + h * k
        return th[:k_sp + 1], th[k_sp + 1:]

    def T_ivc(self) -> float:
        """The mean gas temperature at IVC from the ideal gas law."""
        med = medium(self.medium)
        V = float(geo.volume(self.ivc, self.bore, self.stroke, self.rod, self.cr))
        R = float(med.R(np.array([self.fuel_fraction, self.burned_fraction])))
        return self.p_ivc * V / (self.trapped_mass * R)

    def netlist(self) -> str:
        """The closed-cycle netlist (YAML), values in SI with their units."""
        deg = math.degrees
        from cdasys.components.engine.cylinder import Cylinder

        def unit(k: str) -> str:
            u = getattr(Cylinder, k).unit
            return "" if u in ("1", "") else f" {u}"
        extra = "".join(f", {k}: {v!r}{unit(k)}" for k, v in sorted(self.params.items()))
        theta_ivc = deg(self.ivc) % 720.0
        return f"""description: >
  Closed part of the cycle of operating point {self.name} (IVC to EVO), for the
  combustion calibration (cdasys.systems.studies.closed_cycle).
components:
  crank: {{type: ConstantSpeed, params: {{w_fixed: {self.speed!r} rad/s}},
          start: {{phi: {self.ivc!r} rad}}}}
  cyl:
    type: Cylinder
    params: {{B: {self.bore!r} m, S: {self.stroke!r} m, l_rod: {self.rod!r} m,
             CR: {self.cr!r}, phi_start: {self.ivc!r} rad, p_start: {self.p_ivc!r} Pa,
             T_start: {self.T_ivc()!r} K, T_wall: {self.T_wall!r} K, medium: {self.medium},
             Xi_start: [{self.fuel_fraction!r}, {self.burned_fraction!r}],
             theta_IVC: {theta_ivc!r} deg, theta_EVO: {deg(self.evo)!r} deg,
             theta_merge: {deg(self.evo) + 10.0!r} deg{extra}}}
  cap_intake: {{type: Cap}}
  cap_exhaust: {{type: Cap}}
  spark: {{type: Constant, params: {{k: {self.spark!r} rad}}}}
connections:
  - [crank.flange, cyl.flange]
  - [cyl.intake, cap_intake.port]
  - [cyl.exhaust, cap_exhaust.port]
  - [spark.y, cyl.spark_advance]
experiment: {{domain: crank, crank: crank.phi, stop_angle: {self.evo!r} rad,
             output_angle: {self.step!r} rad, rtol: {self.rtol!r}, atol: {self.atol!r},
             outputs: [cyl.p, cyl.x_b]}}
"""


class ClosedCycle:
    """One operating point's closed cycle, built once, run for any multipliers."""

    def __init__(self, spec: ClosedCycleSpec, options: dict[str, Any] | None = None):
        from ..model import load
        self.spec = spec
        self.theta_pre, self.theta_post = spec.angles()
        with tempfile.TemporaryDirectory(prefix="cdasys-cc-") as d:
            f = Path(d) / f"closed_cycle_{spec.name}.yaml"
            f.write_text(spec.netlist())
            self.model = load(f)
            self.sim = sim = self.model.simulator(progress=False)
        dae = sim.dae
        self.ip = [dae.p.index(f"cyl.{m}") for m in MULTIPLIERS]
        # IVC to the spark (the spark event is applied at the end of this run)
        sim.exp.stop_angle = float(self.theta_pre[-1])
        r = sim.run()
        self.p_pre = np.interp(self.theta_pre, r.angle, r["cyl.p"])
        st = sim.final_state
        if st["d"][dae.d.index("cyl.ign")] < 0.5:
            raise ValueError(f"{spec.name}: no ignition at the spark (nothing to burn?)")
        # the spark to EVO: one integrator call with the multipliers as parameters
        n = len(self.theta_post)
        grid = np.linspace(0.0, 1.0, n + 1)
        # the simulator's integrator defaults (Newton to 1 % of the tolerance: with
        # CVODES's 0.1 the forward sensitivities were 30 % off at rtol 1e-7)
        from cdasys.solver.segments import INTEGRATOR_DEFAULTS
        opts = {"reltol": spec.rtol, "abstol": spec.atol, "max_num_steps": 200000,
                "quad_err_con": True, **INTEGRATOR_DEFAULTS, **(options or {})}
        # the symbolic DAE function: its derivatives with respect to the multipliers are
        # exact (the compiled library has only the state Jacobian)
        integ = ca.integrator("closed_cycle", sim.plugin, sim.f_sx, 0.0, list(grid[1:]),
                              opts)
        C = ca.MX.sym("C", len(MULTIPLIERS))
        p0 = np.array(dae.p0, dtype=float)
        p0[self.ip] = 0.0
        sel = np.zeros((len(p0), len(MULTIPLIERS)))
        for j, i in enumerate(self.ip):
            sel[i, j] = 1.0
        D = float(self.theta_post[-1] - self.theta_pre[-1])
        pp = ca.vertcat(ca.DM(p0) + ca.mtimes(ca.DM(sel), C), ca.DM(st["d"]), ca.DM([D, 0.0]),
                        ca.DM(dae.x_nom), ca.DM(dae.z_nom))
        res = integ(x0=ca.DM(sim._dyn_part(st["x"])), z0=ca.DM(st["z"]), p=pp)
        # the pressure is the gas law of the zones: an output of the states
        from cdasys.solver.dae import output_function
        p_of = output_function(dae, ["cyl.p"], "closed_cycle_p").map(n)
        nd = len(sim.dyn)
        X = ca.MX.zeros(len(dae.x), n)
        for i, k in enumerate(sim.dyn):
            X[k, :] = res["xf"][i, :]
        p_par = ca.vertcat(ca.DM(p0) + ca.mtimes(ca.DM(sel), C), ca.DM(dae.x_nom),
                           ca.DM(dae.z_nom))
        trace = p_of(X, ca.MX(0, n), p_par, ca.DM(st["d"]), res["xf"][nd, :]).T
        self._trace = ca.Function("trace", [C], [trace])
        self._jac = ca.Function("trace_jac", [C], [trace, ca.jacobian(trace, C)])
        self.runs = 0
        self.sensitivity_runs = 0

    def trace(self, C: Any) -> np.ndarray:
        """Pressure (Pa) at `theta_post` for multipliers C (C_DE, C_FKG, C_TFS, C_TLS);
        NaN where the integration fails."""
        self.runs += 1
        try:
            return np.asarray(self._trace(np.asarray(C, dtype=float))).ravel()
        except RuntimeError:
            return np.full(len(self.theta_post), np.nan)

    def trace_and_jacobian(self, C: Any) -> tuple[np.ndarray, np.ndarray]:
        """The trace and its derivatives d p / d C (Pa per unit multiplier), from
        forward sensitivities of the integrator."""
        self.sensitivity_runs += 1
        try:
            t, J = self._jac(np.asarray(C, dtype=float))
            return np.asarray(t).ravel(), np.asarray(J)
        except RuntimeError:
            n = len(self.theta_post)
            return np.full(n, np.nan), np.full((n, len(MULTIPLIERS)), np.nan)

    def mean_trace(self, C: Any, sigma: float = 0.0) -> np.ndarray:
        """The mean over the cycle-to-cycle distribution (`ccv_nodes`) of the trace."""
        f, w = ccv_nodes(sigma)
        return sum(wk * self.trace(np.asarray(C) * fk) for fk, wk in zip(f, w))

    def full(self, C: Any, sigma: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Angles (deg, local) and pressure (Pa) from IVC to EVO (the mean over the
        cycle-to-cycle distribution when sigma > 0)."""
        th = np.degrees(np.concatenate([self.theta_pre, self.theta_post]))
        return th, np.concatenate([self.p_pre, self.mean_trace(C, sigma)])


def splice(theta: np.ndarray, p_cycle: np.ndarray, th_closed: np.ndarray,
           p_closed: np.ndarray) -> np.ndarray:
    """The full cycle p_cycle over theta (deg) with its closed part replaced by the
    closed cycle (th_closed in deg, p_closed): what the analysis of a model cycle and
    the synthetic data use outside IVC-EVO is the measured (or engine) trace."""
    out = np.array(p_cycle, dtype=float)
    inside = (theta >= th_closed[0] - 1e-9) & (theta <= th_closed[-1] + 1e-9)
    out[inside] = np.interp(theta[inside], th_closed, p_closed)
    return out


# -- worker side: models cached per process ---------------------------------------------

_CACHE: dict[str, ClosedCycle] = {}


def closed_cycle(spec: ClosedCycleSpec) -> ClosedCycle:
    """The closed cycle of `spec`, built once per process."""
    k = spec.key()
    cc = _CACHE.get(k)
    if cc is None:
        if len(_CACHE) > 64:
            _CACHE.pop(next(iter(_CACHE)))
        cc = _CACHE[k] = ClosedCycle(spec)
    return cc
