"""Gas properties against Cantera (an independent implementation and data set) and
published constants."""

from __future__ import annotations

import numpy as np
import pytest

from cdasys.components.fluid import thermo
from cdasys.components.fluid.media import medium

ct = pytest.importorskip("cantera")

TEMPS = np.linspace(300.0, 3000.0, 28)


@pytest.fixture(scope="module")
def gri():
    return ct.Solution("gri30.yaml")


@pytest.fixture(scope="module")
def nasa():
    """The species of Cantera's NASA TM-4513 data file (no phase is defined in it)."""
    return {s.name: s for s in ct.Species.list_from_file("nasa_gas.yaml")}


@pytest.mark.parametrize("sp", ["N2", "O2", "CO2", "H2O"])
def test_species_against_gri30(gri, sp):
    s = gri.species(sp).thermo
    for T in TEMPS:
        cp_ct = s.cp(T) / 1000.0          # J/kmol/K -> J/mol/K
        h_ct = s.h(T) / 1000.0
        assert float(thermo.species_cp(sp, T)) == pytest.approx(cp_ct, rel=5e-3)
        assert float(thermo.species_h(sp, T)) == pytest.approx(h_ct, rel=5e-3, abs=50.0)


def test_isooctane_against_nasa_data(nasa):
    s = nasa["C8H18,isooctane"].thermo
    for T in TEMPS:
        assert float(thermo.species_cp("C8H18", T)) == pytest.approx(s.cp(T) / 1e3, rel=5e-3)
        assert float(thermo.species_h("C8H18", T)) == pytest.approx(s.h(T) / 1e3, rel=5e-3)


def test_burned_gas_mixture_against_cantera(gri):
    """The burned-gas lump (8 CO2 + 9 H2O + 47 N2) against a Cantera mixture."""
    med = medium("engine_gas")
    g = gri
    for T in [400.0, 1200.0, 2500.0]:
        g.TPX = T, 1e5, {"CO2": 8, "H2O": 9, "N2": 12.5 * 0.79 / 0.21}
        cp = float(med.cp(T, np.array([0.0, 1.0])))
        h = float(med.h(T, np.array([0.0, 1.0])))
        assert cp == pytest.approx(g.cp_mass, rel=5e-3)
        assert h == pytest.approx(g.enthalpy_mass, rel=5e-3)
        assert float(med.R(np.array([0.0, 1.0]))) == pytest.approx(
            ct.gas_constant / g.mean_molecular_weight, rel=1e-4)


def test_heating_value_and_stoichiometry():
    # Heywood (1988) Table D.4, isooctane: LHV 44.3 MJ/kg (liquid fuel), (A/F)s = 15.1
    assert thermo.lower_heating_value(liquid=True) == pytest.approx(44.3e6, rel=3e-3)
    assert thermo.AFR_STOICH == pytest.approx(15.1, rel=1e-2)


def test_temperature_from_enthalpy_inverts():
    med = medium("engine_gas")
    for T in [250.0, 600.0, 999.0, 1001.0, 2800.0]:
        for Xi in ([0, 0], [0.06, 0.0], [0.0, 1.0], [0.03, 0.4]):
            X = np.array(Xi, dtype=float)
            assert float(med.T_h(med.h(T, X), X)) == pytest.approx(T, rel=1e-9)
