"""The torque indices of the MHSG study (physics notes, section 2), on one cycle sampled
on a uniform crank-angle grid (0.5 deg: 1440 points per 720 deg), for an engine of
n_cyl cylinders whose firing interval is Delta = 720 deg / n_cyl:

    torque deviation   TD = RMS over the cycle of T(theta) - T(theta - Delta)
                       (n_cyl = 4: RMS of T(theta) - T(theta - 180 deg), the notes'
                       definition, unchanged)
    peak-to-peak       PP = max T - min T
    reduction rate     1 - index(with MHSG) / index(without)
    MHSG average power mean over the cycle of |T_m w_m|  (no credit for regeneration),
                       with its motoring and generating parts, and the net electric
                       energy of the cycle

TD is zero exactly when the trace repeats every firing interval (an evenly firing
engine). With T_h the harmonics of the cycle (DFT of the N samples, h = 0..N-1) and
Parseval, TD^2 = (1/N^2) sum_h |T_h|^2 4 sin^2(pi h / n_cyl): every harmonic of the
cycle that is not a multiple of n_cyl (an engine order that is not a firing order)
counts, weighted by 4 sin^2(pi h / n_cyl).

The shift by Delta and the mean over the n_cyl shifts (`firing_shift`, `firing_mean`)
are exact rolls of the samples when N is a multiple of n_cyl (the 0.5 deg grid is, for
n_cyl = 1-6, 8, 9, 10, 12, 15, 16); otherwise they are the band-limited (FFT) shift and
projection of the sampled cycle.
"""

from __future__ import annotations

from typing import Any

import numpy as np

QUARTER = 0.25  # 180 deg of a 720 deg cycle: the firing interval of the four-cylinder


def firing_interval(n_cyl: int) -> float:
    """The firing interval of an evenly spaced engine, 720 deg / n_cyl, in degrees."""
    return 720.0 / _check_n(n_cyl)


def _check_n(n_cyl: int) -> int:
    if int(n_cyl) != n_cyl or n_cyl < 1:
        raise ValueError(f"n_cyl must be a positive whole number, not {n_cyl!r}")
    return int(n_cyl)


def shift_phase(N: int, n_cyl: int = 4, k: int = 1) -> np.ndarray:
    """The factor of harmonic h = 0..N//2 (numpy's rfft bins) of the shift by k firing
    intervals, T(theta) -> T(theta - k Delta): exp(-i 2 pi h k / n_cyl), the Nyquist
    harmonic of an even N (which has no phase) times its real part. For N a multiple
    of n_cyl this is the exact roll by k N / n_cyl samples."""
    n = _check_n(n_cyl)
    h = np.arange(N // 2 + 1)
    ph = np.exp(-2j * np.pi * ((h * k) % n) / n)
    if N % 2 == 0:
        ph[-1] = ph[-1].real
    return ph


def firing_shift(T: np.ndarray, n_cyl: int = 4, k: int = 1) -> np.ndarray:
    """T(theta - k Delta), Delta = 720 deg / n_cyl, for T on a uniform grid over one
    cycle (periodic). An exact roll when len(T) is a multiple of n_cyl, else the
    band-limited shift of `shift_phase`."""
    n = _check_n(n_cyl)
    T = np.asarray(T, dtype=float)
    N = len(T)
    if N % n == 0:
        return np.roll(T, (k * (N // n)) % N)
    return np.fft.irfft(np.fft.rfft(T) * shift_phase(N, n, k), n=N)


def firing_mean(T: np.ndarray, n_cyl: int = 4) -> np.ndarray:
    """The mean of T over its n_cyl firing-interval shifts, mean_k T(theta - k Delta),
    k = 0..n_cyl-1: the part of T that repeats every firing interval. In harmonics it
    keeps the multiples of n_cyl (mean_k exp(-i 2 pi h k / n_cyl) = 1 if n_cyl divides h,
    else 0) and removes the rest: an orthogonal projection. Exact rolls when len(T) is a
    multiple of n_cyl, else that projection by FFT."""
    n = _check_n(n_cyl)
    T = np.asarray(T, dtype=float)
    N = len(T)
    if N % n == 0:
        s = N // n
        return np.mean([np.roll(T, k * s) for k in range(n)], axis=0)
    X = np.fft.rfft(T)
    X[np.arange(len(X)) % n != 0] = 0.0
    return np.fft.irfft(X, n=N)


def torque_deviation(T: np.ndarray, n_cyl: int = 4) -> float:
    """TD = RMS of T(theta) - T(theta - 720 deg / n_cyl) for T on a uniform grid over one
    cycle; n_cyl = 4 (the default): RMS of T(theta) - T(theta - 180 deg)."""
    T = np.asarray(T, dtype=float)
    if n_cyl == 4 and len(T) % 4 != 0:
        # the definition before n_cyl: the nearest whole number of samples to 180 deg
        k = int(round(QUARTER * len(T)))
        return float(np.sqrt(np.mean((T - np.roll(T, k)) ** 2)))
    return float(np.sqrt(np.mean((T - firing_shift(T, n_cyl)) ** 2)))


def peak_to_peak(T: np.ndarray) -> float:
    return float(np.max(T) - np.min(T))


def mhsg_power(tau_m: np.ndarray, w_m: np.ndarray, P_el: np.ndarray | None = None,
               t: np.ndarray | None = None) -> dict[str, float]:
    """Average |P| (W), its motoring and generating parts, and the net electric energy
    of the cycle (J, from P_el over t; positive: drawn from the battery)."""
    P = tau_m * w_m
    out = {"mhsg_average_power": float(np.mean(np.abs(P))),
           "motoring_power": float(np.mean(np.maximum(P, 0.0))),
           "generating_power": float(np.mean(np.minimum(P, 0.0)))}
    if P_el is not None and t is not None:
        out["net_electric_energy"] = float(np.trapezoid(P_el, t))
    return out


def reductions(without: dict[str, float], with_: dict[str, float]) -> dict[str, Any]:
    return {"torque_deviation_reduction": 1.0 - with_["torque_deviation"]
            / without["torque_deviation"],
            "peak_to_peak_reduction": 1.0 - with_["peak_to_peak"] / without["peak_to_peak"]}
