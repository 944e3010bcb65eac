"""Seed 001 (Lvov & Chitalov 2021) Tables 5 and 6 reproduced."""

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.breakage import (
    LogSizeLaw,
    drop_height_breakage_energy,
    drop_weight_specific_energy,
    grinding_efficiency,
    load_ore,
    nominal_breakage_energy,
    useful_specific_power,
)

ORES = ("m1", "m2", "t1")

# Table 6: particle size (mm), then per ore E0.95 (kWh/t), W_s, W_u (kW/t), gamma (%) and E_ij (%)
T6_SIZE = [5.0, 12.5, 35.0, 75.0, 107.5, 122.5]
T6 = {
    "m1": dict(e95=[0.0274, 0.0210, 0.0138, 0.0085, 0.0060, 0.0050],
               ws=[133279.8, 27280.6, 2839.6, 1497.8, 1079.2, 1053.4],
               wu=[132923.5, 27054.3, 2183.5, 481.6, 131.4, 122.8],
               gamma=[0.040, 0.360, 1.600, 30.000, 4.000, 4.000],
               e=[0.040, 0.357, 1.230, 9.646, 0.487, 0.466]),
    "m2": dict(e95=[0.0330, 0.0252, 0.0165, 0.0100, 0.0069, 0.0058],
               ws=[121879.8, 27010.4, 2392.5, 1501.2, 995.9, 961.0],
               wu=[121629.6, 26703.0, 1742.4, 425.5, 140.8, 133.2],
               gamma=[0.025, 0.225, 1.000, 18.750, 2.500, 2.500],
               e=[0.025, 0.222, 0.728, 5.314, 0.353, 0.347]),
    "t1": dict(e95=[0.0422, 0.0335, 0.0237, 0.0165, 0.0131, 0.0118],
               ws=[101134.3, 31596.8, 3266.1, 1994.4, 1519.9, 1436.7],
               wu=[100770.7, 31200.4, 2301.0, 631.3, 233.3, 196.0],
               gamma=[0.035, 0.315, 1.400, 26.250, 3.500, 3.500],
               e=[0.035, 0.311, 0.986, 8.309, 0.537, 0.477]),
}


@pytest.mark.parametrize("ore", ORES)
def test_table5_averages_and_standard_deviations_to_paper_rounding(ore):
    dw = load_ore(f"lvov-chitalov-{ore}").drop_weight
    for j, energies in enumerate(dw.energies_kwh_per_t):
        assert len(energies) == 20
        res = nominal_breakage_energy(energies)
        assert round(res.e50, 4) == pytest.approx(dw.e50_kwh_per_t[j], abs=1e-9)
        assert round(res.sigma, 4) == pytest.approx(dw.sigma_kwh_per_t[j], abs=1e-9)


@pytest.mark.parametrize("ore", ORES)
def test_table5_e95_within_two_units_of_the_last_digit(ore):
    # The paper's E0.95 is sometimes the sum of its rounded E0.5 and sigma, sometimes not; one value
    # (M1, 24.45 mm: 0.0165 against 0.0167 from its own 20 energies) departs by 1.7 units of 1e-4.
    dw = load_ore(f"lvov-chitalov-{ore}").drop_weight
    for j, energies in enumerate(dw.energies_kwh_per_t):
        res = nominal_breakage_energy(energies)
        assert res.e95 == pytest.approx(dw.e95_kwh_per_t[j], abs=2.0e-4)


@pytest.mark.parametrize("ore", ORES)
def test_table6_e95_from_table5_logarithmic_dependence_within_5_percent(ore):
    dw = load_ore(f"lvov-chitalov-{ore}").drop_weight
    law = LogSizeLaw.fit(dw.size_mm, [nominal_breakage_energy(e).e95 for e in dw.energies_kwh_per_t])
    np.testing.assert_allclose(law(T6_SIZE), T6[ore]["e95"], rtol=0.05)
    # fitted to the paper's own E0.95 column it is within 1.5 %
    law_paper = LogSizeLaw.fit(dw.size_mm, dw.e95_kwh_per_t)
    np.testing.assert_allclose(law_paper(T6_SIZE), T6[ore]["e95"], rtol=0.015)


def test_table6_every_eij_and_charge_efficiency_29_87_percent():
    """From the paper's own W_u and W_s: checks the sum over fractions and ores (arithmetic of the efficiency)."""
    wu = np.concatenate([T6[o]["wu"] for o in ORES])
    ws = np.concatenate([T6[o]["ws"] for o in ORES])
    gamma = np.concatenate([T6[o]["gamma"] for o in ORES])
    total, terms = grinding_efficiency(wu, ws, gamma)
    np.testing.assert_allclose(terms, np.concatenate([T6[o]["e"] for o in ORES]), rtol=0, atol=0.0005 + 1e-9)
    assert round(total, 2) == 29.87
    assert gamma.sum() == pytest.approx(100.0)


def test_table6_efficiency_from_spectra_and_the_table5_size_law():
    """The route a user takes: E0.95 at the Table 6 sizes from the log-size law fitted to Table 5's particle
    energies, then W_u read from each fraction's cumulative specific-power spectrum at that energy. The
    synthetic spectra hold W_s below 1e-4 kWh/t and fall log-linearly through the paper's (E0.95, W_u) to 0 at
    10 E0.95, so the 0.1-4 % by which the law misses Table 6's E0.95 moves W_u by under 2 %: the charge
    efficiency comes out within 0.3 points of the paper's 29.87 %."""
    wu, ws, gamma = [], [], []
    for ore in ORES:
        dw = load_ore(f"lvov-chitalov-{ore}").drop_weight
        law = LogSizeLaw.fit(dw.size_mm, [nominal_breakage_energy(e).e95 for e in dw.energies_kwh_per_t])
        for j, size in enumerate(T6_SIZE):
            e95_paper, w_s, w_u = T6[ore]["e95"][j], T6[ore]["ws"][j], T6[ore]["wu"][j]
            energy = np.array([1e-5, 1e-4, e95_paper, 10 * e95_paper])
            spectrum = np.array([w_s, w_s, w_u, 0.0])
            u, s = useful_specific_power(energy, spectrum, law(size))
            wu.append(u)
            ws.append(s)
            gamma.append(T6[ore]["gamma"][j])
    total, _ = grinding_efficiency(np.array(wu), np.array(ws), np.array(gamma))
    assert total == pytest.approx(29.87, abs=0.3)


def test_useful_power_reads_the_cumulative_spectrum_at_e95():
    energy = np.array([1e-4, 1e-3, 1e-2, 1e-1])
    cumulative = np.array([1000.0, 600.0, 100.0, 0.0])
    wu, ws = useful_specific_power(energy, cumulative, 1e-2)
    assert (wu, ws) == (100.0, 1000.0)
    wu_mid, _ = useful_specific_power(energy, cumulative, np.sqrt(1e-3 * 1e-2))
    assert wu_mid == pytest.approx(350.0)


def test_drop_weight_energy_formula_units():
    # 2.7034 kg from 0.1 m onto a 100 g particle: 2.7034*0.1*9.80665/(3.6*100) kWh/t
    e = drop_weight_specific_energy(2.7034, 0.1, 100.0)
    assert e == pytest.approx(2.7034 * 0.1 * 9.80665 / 360.0, rel=1e-14)
    # same number from J/kg: m g h / m_p / 3600
    assert e == pytest.approx(2.7034 * 9.80665 * 0.1 / 0.1 / 3600.0, rel=1e-12)
    e_mean, nominal = drop_height_breakage_energy(2.7034, [0.05, 0.06, 0.07], 120.0)
    assert e_mean == pytest.approx(nominal.e50, rel=1e-12)


def test_bad_input():
    with pytest.raises(InputError, match="weight_mass_kg"):
        drop_weight_specific_energy(0.0, 0.1, 100.0)
    with pytest.raises(InputError, match="at least two"):
        nominal_breakage_energy([0.01])
    with pytest.raises(InputError, match="exceed"):
        grinding_efficiency([2.0], [1.0], [100.0])
