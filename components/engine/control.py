"""Engine-level sampled blocks: the cycle monitor and the engine control unit."""

from __future__ import annotations

import math

import numpy as np

from ..base import Parameter, RealInput, RealOutput, SampledBlock
from ..fluid.thermo import AFR_STOICH

CYCLE = 4 * math.pi


class CycleMonitor(SampledBlock):
    """Once per engine cycle: the peak cylinder pressure (mean over the firing
    cylinders' peaks) and the mean crank speed of the cycle just finished, for the
    Chen-Flynn friction (paper Eq. 11 uses cycle values).

    Inputs: p (the cylinder pressures, size n_cyl), w (crank speed), deac (size n_cyl).
    """

    n_cyl = Parameter(kind="int", default=4, description="number of cylinders")
    p = RealInput("Pa", "cylinder pressures", size=4)
    w = RealInput("rad/s", "crank speed")
    PcylMax = RealOutput("Pa", "mean of the firing cylinders' peak pressures")
    N_mean = RealOutput("rad/s", "mean crank speed of the cycle")

    def initial_outputs(self):
        return {"PcylMax": 20e5, "N_mean": 104.72}

    def update(self, t, inputs, buffers):
        P = np.atleast_2d(buffers["p"])
        if P.shape[1] < 3:
            return {}
        peaks = P.max(axis=1)
        firing = peaks[peaks > 1.5 * np.median(peaks) * 0 + 0.5 * peaks.max()]
        tb = buffers["t"]
        w_mean = float(np.trapezoid(buffers["w"], tb) / (tb[-1] - tb[0])) if tb[-1] > tb[0] \
            else float(inputs["w"])
        return {"PcylMax": float(firing.mean()), "N_mean": w_mean}


class EngineControl(SampledBlock):
    """Engine control unit, once per engine cycle (period 720 deg):

    - fuelling for a target equivalence ratio: the fuel of each firing cylinder for the
      next cycle is the air it inducted in the last, scaled by the change of its intake
      manifold pressure since the start of that cycle (speed-density with a volumetric
      efficiency learned every cycle), / (AFR_s phi_target) (AFR_s of iso-octane with the
      model's air, `fluid/thermo.py`);
    - spark advance from a table over speed and BMEP (bilinear, held at the edges);
    - a throttle loop that reaches the target BMEP: the BMEP of the last cycle from the
      mean brake torque, BMEP = 4 pi <T_b> / V_d, and a discrete PI on the throttle angle.

    Inputs: torque (brake torque), w (crank speed), air (each cylinder's air inducted
    since the start, size n_cyl). Outputs: throttle [rad], spark [rad], fuel [kg] (size
    n_cyl), deac (size n_cyl), BMEP [Pa] (measured, for the record).
    """

    n_cyl = Parameter(kind="int", default=4, description="number of cylinders")
    V_d = Parameter("m^3", 1.58e-3, "engine displacement", min=0.0, min_inclusive=False)
    BMEP_target = Parameter("Pa", 2e5, "target brake mean effective pressure")
    phi_target = Parameter("1", 1.0, "target equivalence ratio", min=0.1)
    deactivated = Parameter("1", [0, 0, 0, 0], "1 for each deactivated cylinder",
                            kind="array", structural=True)
    throttle_start = Parameter("rad", math.radians(8.0), "throttle angle before the loop")
    throttle_min = Parameter("rad", 0.0, "throttle limit, closed")
    throttle_max = Parameter("rad", math.radians(85.0), "throttle limit, open")
    Kp = Parameter("rad/Pa", math.radians(0.3) / 1e5, "proportional gain, per Pa of BMEP")
    Ki = Parameter("rad/Pa", math.radians(0.3) / 1e5, "integral gain per cycle")
    spark_speeds = Parameter("rad/s", [104.72, 314.16], "speeds of the spark table",
                             kind="array", structural=True)
    spark_bmeps = Parameter("Pa", [2e5, 8e5], "BMEPs of the spark table", kind="array",
                            structural=True)
    spark_table = Parameter("rad", [0.305, 0.25, 0.4, 0.35],
                            "spark advance, row per speed (MBT)", kind="array")
    fuel_start = Parameter("kg", 8e-6, "fuel per firing cylinder in the first cycle")
    stop_when_converged = Parameter(kind="bool", default=False,
                                    description="end the run at a steady state")
    bmep_tol = Parameter("Pa", 500.0, "steady state: |BMEP - target| below this")
    change_tol = Parameter("1", 5e-4, "steady state: relative BMEP change per cycle below")
    steady_cycles = Parameter(kind="int", default=3,
                              description="steady state: for this many cycles in a row")
    torque = RealInput("N*m", "brake torque")
    w = RealInput("rad/s", "crank speed")
    air = RealInput("kg", "air inducted by each cylinder since the start", size=4)
    map = RealInput("Pa", "intake manifold pressure of each cylinder (0: not measured)",
                    size=4, default=0.0)
    throttle = RealOutput("rad", "throttle angle")
    spark = RealOutput("rad", "spark advance")
    fuel = RealOutput("kg", "fuel per cycle for each cylinder", size=4)
    deac = RealOutput("1", "deactivation of each cylinder", size=4)
    BMEP = RealOutput("Pa", "BMEP of the last cycle")

    def initial_outputs(self):
        P = self.param
        deac = np.asarray(P["deactivated"], dtype=float)
        return {"throttle": P["throttle_start"], "spark": self._spark(104.72, P["BMEP_target"]),
                "fuel": P["fuel_start"] * (1 - deac), "deac": deac, "BMEP": 0.0}

    def _spark(self, w: float, bmep: float) -> float:
        P = self.param
        ws, bs = np.asarray(P["spark_speeds"]), np.asarray(P["spark_bmeps"])
        tab = np.asarray(P["spark_table"], dtype=float).reshape(len(ws), len(bs))
        rows = [np.interp(bmep, bs, tab[i]) for i in range(len(ws))]
        return float(np.interp(w, ws, rows))

    def update(self, t, inputs, buffers):
        P = self.param
        st = self.state
        deac = np.asarray(P["deactivated"], dtype=float)
        air_now = np.asarray(inputs["air"], dtype=float)
        tb = buffers["t"]
        out = {"deac": deac}
        map_now = np.asarray(inputs.get("map", np.zeros(len(deac))), dtype=float)
        if "air" not in st:            # the first sample: nothing measured yet
            st["air"] = air_now
            st["map"] = map_now
            st["u"] = float(P["throttle_start"])
            return out
        air = air_now - st["air"]
        st["air"] = air_now
        if np.all(map_now > 0) and np.all(st["map"] > 0):
            air = air * map_now / st["map"]       # speed-density correction
        st["map"] = map_now
        fuel = np.where(deac > 0.5, 0.0, np.maximum(air, 0.0) / (AFR_STOICH * P["phi_target"]))
        span = tb[-1] - tb[0]
        ang = buffers.get("angle")
        # BMEP is the work per cycle: the torque averaged over crank angle, not time
        T_mean = float(np.trapezoid(buffers["torque"], ang) / (ang[-1] - ang[0])) \
            if ang is not None else float(np.trapezoid(buffers["torque"], tb) / span)
        bmep = 4 * math.pi * T_mean / P["V_d"]
        w_mean = float(np.trapezoid(buffers["w"], tb) / span)
        e = P["BMEP_target"] - bmep
        u = st["u"] + P["Ki"] * e
        u = min(max(u, P["throttle_min"]), P["throttle_max"])
        st["u"] = u
        thr = min(max(u + P["Kp"] * e, P["throttle_min"]), P["throttle_max"])
        out.update({"fuel": fuel, "throttle": thr, "BMEP": bmep,
                    "spark": self._spark(w_mean, P["BMEP_target"])})
        change = abs(bmep - st.get("bmep", math.inf)) / max(abs(bmep), 1.0)
        st["bmep"] = bmep
        steady = abs(e) < P["bmep_tol"] and change < P["change_tol"]
        st["steady"] = st.get("steady", 0) + 1 if steady else 0
        if P["stop_when_converged"] and st["steady"] >= P["steady_cycles"]:
            self.request_stop(f"steady state after cycle {int(round(t / span)) if span else 0}"
                              f": BMEP {bmep / 1e5:.4f} bar")
        return out
