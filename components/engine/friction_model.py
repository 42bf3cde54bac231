"""The rubbing and accessory friction of a spark-ignition engine from its design, and
the Chen-Flynn coefficients of the engine fitted to it.

The reference is Patton, Nitschke and Heywood's friction model (SAE 890836) as Sandoval
and Heywood revised it for engines of the 1990s and 2000s (D. Sandoval, "An Improved
Friction Model for Spark Ignition Engines", B.S. thesis, MIT, 2002; Sandoval and
Heywood, SAE 2003-01-0725). Its terms, in the thesis's units (bore B, stroke S, bearing
diameters D and lengths L in mm, speed N in rev/min, mean piston speed S_p in m/s,
results in kPa; n_c cylinders, n_b main bearings, n_v valves, mu/mu0 the oil's
viscosity over the reference oil's)::

    crankshaft    1.22e5 D_b / (B^2 S n_c) + 3.03e-4 sqrt(mu/mu0) N D_b^3 L_b n_b / (B^2 S n_c)
                  + 1.35e-10 D_b^2 N^2 n_b / n_c                                  (Eq. 7.b)
    reciprocating 2.94e2 sqrt(mu/mu0) S_p / B + 4.06e4 (1 + 500/N) / B^2
                  + 3.03e-4 sqrt(mu/mu0) N D_r^3 L_r n_c / (B^2 S n_c)            (Eq. 8.b)
    gas loading   6.89 (p_i/p_a) [0.088 sqrt(mu/mu0) r_c + 0.182 r_c^(1.33 - 2 K S_p)],
                  K = 2.38e-2 s/m                                                 (Eq. 9.b)
    valvetrain    244 sqrt(mu/mu0) N n_cb / (B^2 S n_c) + 4.12 (camshaft bearing seals)
                  + C_ff (1 + 500/N) n_v / (S n_c)               (flat followers; or
                    C_rf N n_v / (S n_c) for roller followers)
                  + C_oh sqrt(mu/mu0) L_v^1.5 N^0.5 n_v / (B S n_c)
                  + C_om (1 + 500/N) L_v n_v / (S n_c)                            (Eq. 10.b)
    auxiliary     6.23 + 5.22e-3 N - 1.79e-7 N^2   (oil and water pumps, alternator; Eq. 11)

with C_ff, C_rf, C_oh, C_om of the valvetrain's layout (the thesis's Table 4.2). The
pumping terms of the model (its Eq. 12-13) are left out: the cycle simulation has the
pumping work in the cylinder pressure.

The engine's friction component (ChenFlynnFriction, paper Eq. 11) and the MHSG
controller's estimate use FMEP = C0 + C1 PcylMax + C2 N + C3 N^2. Its coefficients here,
CHEN_FLYNN, are the least-squares fit of that form to the model above for the paper's
engine (ENGINE_DESIGN), over 1000-4000 rpm and intake pressures of 0.3-1.0 bar, with the
gas-loading term carried by PcylMax through PEAK_PER_INTAKE (the paper fitted the same
form to its test-bench FMEP by least squares: section 3.2 of Jeong et al. 2021).
tests/test_engine_components.py re-derives the fit and holds it to the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the valvetrain constants C_ff [kPa mm], C_rf [kPa mm min], C_oh [kPa mm^0.5 min^0.5],
#: C_om [kPa] of each layout (Sandoval 2002, Table 4.2)
VALVETRAIN_CONSTANTS = {
    "sohc_finger_follower": (600.0, 0.0227, 0.2, 42.8),
    "sohc_rocker_arm": (400.0, 0.0151, 0.5, 21.4),
    "sohc_direct_acting": (200.0, 0.0076, 0.5, 10.7),
    "dohc_finger_follower": (600.0, 0.0227, 0.2, 25.8),
    "dohc_direct_acting": (133.0, 0.0050, 0.5, 10.7),
    "ohv": (400.0, 0.5, 0.5, 32.1),
}
#: the constant of the rings' gas-loading exponent [s/m] (Sandoval 2002, p. 36)
RING_GAS_LOADING_K = 2.38e-2


@dataclass(frozen=True)
class FrictionDesign:
    """The design data the friction model takes, in SI units.

    bore, stroke [m]; n_cyl; compression_ratio [1]; valves_per_cylinder; valve_lift [m]
    (the mean of the valves' maximum lifts); main and rod bearing diameters and lengths
    [m]; main_bearings (default n_cyl + 1); camshaft_bearings (default: per camshaft
    n_cyl + 1); valvetrain (a key of VALVETRAIN_CONSTANTS); follower ("flat" or "roller");
    oil_viscosity_ratio (mu/mu0, the reference oil's 1).
    """

    bore: float
    stroke: float
    n_cyl: int
    compression_ratio: float
    valves_per_cylinder: int
    valve_lift: float
    main_bearing_diameter: float
    main_bearing_length: float
    rod_bearing_diameter: float
    rod_bearing_length: float
    main_bearings: int | None = None
    camshaft_bearings: int | None = None
    valvetrain: str = "dohc_direct_acting"
    follower: str = "flat"
    oil_viscosity_ratio: float = 1.0

    def __post_init__(self) -> None:
        if self.valvetrain not in VALVETRAIN_CONSTANTS:
            raise ValueError(f"valvetrain {self.valvetrain!r}: one of "
                             f"{', '.join(VALVETRAIN_CONSTANTS)}")
        if self.follower not in ("flat", "roller"):
            raise ValueError(f"follower {self.follower!r}: flat or roller")


#: The paper's engine (Jeong et al. 2021, Table 1: bore 72 mm, stroke 97 mm, CR 12, four
#: valves a cylinder; models/lib/cylinder_unit.yaml: lifts 8.5 and 8 mm). Not in the
#: paper, assumed typical of a 1.6 L inline-4 of its class (unverified): DOHC with
#: direct-acting flat (bucket) tappets, main bearings 48 x 18 mm, rod bearings 42 x 16 mm.
ENGINE_DESIGN = FrictionDesign(
    bore=0.072, stroke=0.097, n_cyl=4, compression_ratio=12.0, valves_per_cylinder=4,
    valve_lift=8.25e-3, main_bearing_diameter=0.048, main_bearing_length=0.018,
    rod_bearing_diameter=0.042, rod_bearing_length=0.016)

#: the peak cylinder pressure over the intake manifold pressure of the paper's engine
#: at its MBT spark, which carries the gas-loading term (Eq. 9.b, in p_i) into the
#: Chen-Flynn form (in PcylMax): 59-72 in models/normal.yaml at 1000 rpm / 2 bar,
#: 3000 rpm / 2 bar and 2000 rpm / 6 bar with these coefficients (measured 2026-12-25)
PEAK_PER_INTAKE = 65.0


def sandoval_heywood_fmep(design: FrictionDesign, speed: float | np.ndarray,
                          p_intake: float | np.ndarray,
                          p_ambient: float = 1.01325e5) -> dict[str, np.ndarray]:
    """Each term of the model's friction mean effective pressure [Pa] at the crank
    speed [rad/s] and the intake manifold pressure [Pa]: crankshaft, reciprocating,
    gas_loading, valvetrain, auxiliary, and their total (no pumping)."""
    d = design
    mm = 1e3
    B, S = d.bore * mm, d.stroke * mm
    nc = float(d.n_cyl)
    N = np.asarray(speed, dtype=float) * 60.0 / (2.0 * math.pi)
    if np.any(N <= 0):
        raise ValueError("the friction model needs a positive speed")
    Sp = 2.0 * d.stroke * N / 60.0
    visc = math.sqrt(d.oil_viscosity_ratio)
    Db, Lb = d.main_bearing_diameter * mm, d.main_bearing_length * mm
    Dr, Lr = d.rod_bearing_diameter * mm, d.rod_bearing_length * mm
    nb = d.main_bearings if d.main_bearings is not None else d.n_cyl + 1
    cams = 2 if d.valvetrain.startswith("dohc") else 1
    ncb = d.camshaft_bearings if d.camshaft_bearings is not None else cams * (d.n_cyl + 1)
    nv = float(d.valves_per_cylinder * d.n_cyl)
    Lv = d.valve_lift * mm
    rc = d.compression_ratio
    cff, crf, coh, com = VALVETRAIN_CONSTANTS[d.valvetrain]

    crank = (1.22e5 * Db / (B * B * S * nc)
             + 3.03e-4 * visc * N * Db ** 3 * Lb * nb / (B * B * S * nc)
             + 1.35e-10 * Db * Db * N * N * nb / nc)
    recip = (2.94e2 * visc * Sp / B + 4.06e4 * (1.0 + 500.0 / N) / (B * B)
             + 3.03e-4 * visc * N * Dr ** 3 * Lr * nc / (B * B * S * nc))
    gas = (6.89 * np.asarray(p_intake, dtype=float) / p_ambient
           * (0.088 * visc * rc + 0.182 * rc ** (1.33 - 2.0 * RING_GAS_LOADING_K * Sp)))
    follower = (cff * (1.0 + 500.0 / N) * nv / (S * nc) if d.follower == "flat"
                else crf * N * nv / (S * nc))
    valve = (244.0 * visc * N * ncb / (B * B * S * nc) + 4.12 + follower
             + coh * visc * Lv ** 1.5 * np.sqrt(N) * nv / (B * S * nc)
             + com * (1.0 + 500.0 / N) * Lv * nv / (S * nc))
    aux = 6.23 + 5.22e-3 * N - 1.79e-7 * N * N
    kPa = 1e3
    terms = {"crankshaft": crank, "reciprocating": recip, "gas_loading": gas,
             "valvetrain": valve, "auxiliary": aux}
    out = {k: np.asarray(v, dtype=float) * kPa for k, v in terms.items()}
    out["total"] = sum(out.values())
    return out


def fit_chen_flynn(design: FrictionDesign = ENGINE_DESIGN,
                   speeds_rpm: tuple[float, float] = (1000.0, 4000.0),
                   p_intakes: tuple[float, float] = (0.3e5, 1.0e5),
                   peak_per_intake: float = PEAK_PER_INTAKE) -> tuple[float, float, float, float]:
    """C0 [Pa], C1 [1], C2 [Pa s/rad], C3 [Pa s^2/rad^2] of FMEP = C0 + C1 PcylMax +
    C2 N + C3 N^2 (N in rad/s), the least-squares fit to sandoval_heywood_fmep over a
    grid of speeds and intake pressures, PcylMax = peak_per_intake p_intake."""
    n = np.linspace(*speeds_rpm, 31) * 2.0 * math.pi / 60.0
    p = np.linspace(*p_intakes, 15)
    N, P = (a.ravel() for a in np.meshgrid(n, p))
    y = sandoval_heywood_fmep(design, N, P)["total"]
    A = np.column_stack([np.ones_like(N), peak_per_intake * P, N, N * N])
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    return tuple(float(x) for x in c)


#: ChenFlynnFriction's and the MHSG controller's default coefficients: fit_chen_flynn()
#: for ENGINE_DESIGN (C0 [Pa], C1 [1], C2 [Pa s/rad], C3 [Pa s^2/rad^2]), to four digits
CHEN_FLYNN = (5.495e4, 3.218e-3, 92.13, 0.1494)
