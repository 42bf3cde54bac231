"""Thermodynamic properties of the engine gas from NASA 7-coefficient polynomials.

Species data (two temperature ranges, split at 1000 K), per mole::

    cp/Ru = a1 + a2 T + a3 T^2 + a4 T^3 + a5 T^4
    h/(Ru T) = a1 + a2 T/2 + a3 T^2/3 + a4 T^3/4 + a5 T^4/5 + a6/T

Sources: N2, O2, CO2, H2O from GRI-Mech 3.0 (Smith et al., thermo30.dat, as shipped in
Cantera's gri30.yaml); iso-octane C8H18 from McBride, Gordon and Reno, NASA TM-4513
(1993), as in Cantera's nasa_gas.yaml ("C8H18,isooctane"). Enthalpies include the
enthalpy of formation, so burning fuel and air into products releases the heating value.

The three lumps of the engine gas (mass fractions carried on fluid ports):
    air     0.79 N2 + 0.21 O2 by mole (argon counted as nitrogen)
    fuel    iso-octane vapour, the gasoline surrogate. Its lower heating value from these
            data is 44.65 MJ/kg as vapour; direct injection brings it in as liquid, with
            the heat of vaporisation H_VAP_FUEL = 35.1 kJ/mol (NIST Chemistry WebBook,
            2,2,4-trimethylpentane, 298 K) = 307 kJ/kg, which gives 44.3 MJ/kg for the
            liquid (Heywood 1988, Table D.4: 44.3 MJ/kg)
    burned  products of stoichiometric combustion, C8H18 + 12.5 (O2 + 3.762 N2) ->
            8 CO2 + 9 H2O + 47.02 N2, without dissociation

Lean mixtures keep their excess air as air; rich mixtures keep the excess fuel as fuel
(CO and H2 of rich combustion are not modelled). Validity: 300-3000 K (data to 3500 K).
"""

from __future__ import annotations

from typing import Any

from .. import fn
from .media import Medium, _k, register_medium

RU = 8.314462618  # J/(mol K), CODATA 2018

#: molar masses [kg/mol] (IUPAC atomic weights: C 12.011, H 1.008, N 14.007, O 15.999)
MOLAR_MASS = {
    "N2": 28.0134e-3, "O2": 31.9988e-3, "CO2": 44.0095e-3, "H2O": 18.01528e-3,
    "C8H18": 114.2285e-3,
}

#: NASA-7 coefficients: (T_mid, low range a1..a7, high range a1..a7)
NASA7 = {
    "N2": (1000.0,
           [3.298677, 0.0014082404, -3.963222e-06, 5.641515e-09, -2.444854e-12,
            -1020.8999, 3.950372],
           [2.92664, 0.0014879768, -5.68476e-07, 1.0097038e-10, -6.753351e-15,
            -922.7977, 5.980528]),
    "O2": (1000.0,
           [3.78245636, -0.00299673416, 9.84730201e-06, -9.68129509e-09, 3.24372837e-12,
            -1063.94356, 3.65767573],
           [3.28253784, 0.00148308754, -7.57966669e-07, 2.09470555e-10, -2.16717794e-14,
            -1088.45772, 5.45323129]),
    "CO2": (1000.0,
            [2.35677352, 0.00898459677, -7.12356269e-06, 2.45919022e-09, -1.43699548e-13,
             -48371.9697, 9.90105222],
            [3.85746029, 0.00441437026, -2.21481404e-06, 5.23490188e-10, -4.72084164e-14,
             -48759.166, 2.27163806]),
    "H2O": (1000.0,
            [4.19864056, -0.0020364341, 6.52040211e-06, -5.48797062e-09, 1.77197817e-12,
             -30293.7267, -0.849032208],
            [3.03399249, 0.00217691804, -1.64072518e-07, -9.7041987e-11, 1.68200992e-14,
             -30004.2971, 4.9667701]),
    "C8H18": (1000.0,
              [0.815737338, 0.0732643959, 1.78300688e-05, -6.9358962e-08, 3.21629382e-11,
               -30477.2862, 24.1509994],
              [15.9899273, 0.055318479, -1.95267072e-05, 3.11779172e-09, -1.85312577e-13,
               -35875.7973, -60.1161414]),
}

#: lump compositions, moles per mole of lump
AIR_O2 = 0.21
LUMPS_MOLES = {
    "air": {"N2": 1 - AIR_O2, "O2": AIR_O2},
    "fuel": {"C8H18": 1.0},
    "burned": {"CO2": 8.0, "H2O": 9.0, "N2": 12.5 * (1 - AIR_O2) / AIR_O2},
}


def _mass_fractions(moles: dict[str, float]) -> dict[str, float]:
    m = {s: n * MOLAR_MASS[s] for s, n in moles.items()}
    tot = sum(m.values())
    return {s: v / tot for s, v in m.items()}


LUMP_Y = {k: _mass_fractions(v) for k, v in LUMPS_MOLES.items()}
LUMP_M = {k: sum(n * MOLAR_MASS[s] for s, n in v.items()) / sum(v.values())
          for k, v in LUMPS_MOLES.items()}

#: heat of vaporisation of iso-octane at 298 K [J/kg] (NIST WebBook: 35.1 kJ/mol)
H_VAP_FUEL = 35.1e3 / MOLAR_MASS["C8H18"]

#: stoichiometric air/fuel mass ratio of iso-octane with this air
AFR_STOICH = 12.5 / AIR_O2 * LUMP_M["air"] / MOLAR_MASS["C8H18"]


def _poly_cp(a: list[float], tau: Any) -> Any:
    return a[0] + tau * (a[1] + tau * (a[2] + tau * (a[3] + tau * a[4])))


def _poly_h(a: list[float], tau: Any) -> Any:
    """h/(Ru) in K: T*(a1 + a2 T/2 + ...) + a6."""
    return tau * (a[0] + tau * (a[1] / 2 + tau * (a[2] / 3 + tau * (a[3] / 4 + tau * a[4] / 5)))
                  ) + a[5]


def species_cp(name: str, T: Any) -> Any:
    """Molar heat capacity [J/(mol K)] of a species."""
    tm, lo, hi = NASA7[name]
    tau = T / _k(T, 1.0, "K")
    c = fn.if_else(tau < tm, _poly_cp(lo, tau), _poly_cp(hi, tau))
    return c * _k(T, RU, "J/(mol*K)")


def species_h(name: str, T: Any) -> Any:
    """Molar enthalpy [J/mol] of a species, with its enthalpy of formation."""
    tm, lo, hi = NASA7[name]
    tau = T / _k(T, 1.0, "K")
    h = fn.if_else(tau < tm, _poly_h(lo, tau), _poly_h(hi, tau))
    return h * _k(T, RU, "J/mol")


def _lump_coefficients(lump: str) -> tuple[list[float], list[float]]:
    """NASA-7 coefficients of a lump per unit mass [J/(kg K) ...]: the mass-weighted sums
    of its species' coefficients times R_u / M (exact: a lump is a fixed mixture)."""
    lo, hi = [0.0] * 6, [0.0] * 6
    for sp, y in LUMP_Y[lump].items():
        _tm, a_lo, a_hi = NASA7[sp]
        f = y * RU / MOLAR_MASS[sp]
        for j in range(6):
            lo[j] += f * a_lo[j]
            hi[j] += f * a_hi[j]
    return lo, hi


#: per-kg coefficients of the lumps (air, fuel, burned), low and high range (T_MID)
LUMP_COEFFS = {k: _lump_coefficients(k) for k in ("air", "fuel", "burned")}
T_MID = 1000.0


def _cp_poly(b: Any, tau: Any) -> Any:
    return b[0] + tau * (b[1] + tau * (b[2] + tau * (b[3] + tau * b[4])))


def _h_poly(b: Any, tau: Any) -> Any:
    return tau * (b[0] + tau * (b[1] / 2 + tau * (b[2] / 3 + tau * (b[3] / 4 + tau * b[4] / 5)))
                  ) + b[5]


class EngineGas(Medium):
    """Air, iso-octane vapour and stoichiometric burned gas with NASA-7 properties.

    The properties of a mixture are evaluated as one NASA-7 polynomial whose coefficients
    are the mass-fraction mix of the lumps' (exact, since the polynomials are linear in
    their coefficients): one Horner evaluation per range instead of one per species."""

    name = "engine_gas"
    R_lumps = tuple(RU / LUMP_M[k] for k in ("air", "fuel", "burned"))

    def _lump_poly(self, poly: Any, lump: str, T: Any, unit: str) -> Any:
        lo, hi = LUMP_COEFFS[lump]
        tau = T / _k(T, 1.0, "K")
        return fn.if_else(tau < T_MID, poly(lo, tau), poly(hi, tau)) * _k(T, 1.0, unit)

    def h_lumps(self, T: Any) -> tuple[Any, Any, Any]:
        return tuple(self._lump_poly(_h_poly, k, T, "J/kg") for k in ("air", "fuel",
                                                                        "burned"))

    def cp_lumps(self, T: Any) -> tuple[Any, Any, Any]:
        return tuple(self._lump_poly(_cp_poly, k, T, "J/(kg*K)") for k in ("air", "fuel",
                                                                             "burned"))

    def _mix_poly(self, poly: Any, T: Any, Xi: Any, unit: str) -> Any:
        tau = T / _k(T, 1.0, "K")
        xf, xb = Xi[0], Xi[1]
        out = []
        for r in (0, 1):
            a, f, b = (LUMP_COEFFS[k][r] for k in ("air", "fuel", "burned"))
            c = [a[j] + xf * (f[j] - a[j]) + xb * (b[j] - a[j]) for j in range(6)]
            out.append(poly(c, tau))
        return fn.if_else(tau < T_MID, out[0], out[1]) * _k(T, 1.0, unit)

    def h(self, T: Any, Xi: Any) -> Any:
        return self._mix_poly(_h_poly, T, Xi, "J/kg")

    def cp(self, T: Any, Xi: Any) -> Any:
        return self._mix_poly(_cp_poly, T, Xi, "J/(kg*K)")

    def u(self, T: Any, Xi: Any) -> Any:
        return self.h(T, Xi) - self.R(Xi, T) * T


ENGINE_GAS = EngineGas()
register_medium(ENGINE_GAS)


def lower_heating_value(T: float = 298.15, liquid: bool = False) -> float:
    """LHV [J/kg fuel] from the lump enthalpies: burning 1 kg of fuel (vapour, or liquid
    with H_VAP_FUEL) with its stoichiometric air into burned gas at T, water as vapour."""
    ha, hf, hb = (float(v) for v in ENGINE_GAS.h_lumps(T))
    lhv = (hf + AFR_STOICH * ha) - (1 + AFR_STOICH) * hb
    return lhv - H_VAP_FUEL if liquid else lhv


__all__ = ["EngineGas", "ENGINE_GAS", "species_cp", "species_h", "MOLAR_MASS", "NASA7",
           "LUMP_Y", "LUMP_M", "AFR_STOICH", "H_VAP_FUEL", "lower_heating_value", "RU"]
