"""The Lvov-Chitalov drop-weight method and useful-energy grinding efficiency (Lvov & Chitalov 2021, Tables 4-6).

Energies in this method are in kWh/t, as in the paper (1 kWh/t = 3.6 J/g = 3600 J/kg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from millsim._validation import InputError, require_nonnegative, require_positive

STANDARD_GRAVITY = 9.80665  # m/s2
KWH_PER_T_IN_J_PER_KG = 3600.0


def drop_weight_specific_energy(weight_mass_kg, drop_height_m, particle_mass_g, gravity=STANDARD_GRAVITY):
    """Specific impact energy of a drop-weight test, Ecs = Q_w h G / (3.6 Q_p), kWh/t.

    Q_w: drop weight mass (kg); h: drop height (m); Q_p: particle mass (g); G: gravity (m/s2).
    Source: Lvov & Chitalov (2021), eq. for E_cs(j)0.5 after Table 4.
    """
    require_positive("weight_mass_kg", weight_mass_kg)
    require_nonnegative("drop_height_m", drop_height_m)
    require_positive("particle_mass_g", particle_mass_g)
    out = weight_mass_kg * np.asarray(drop_height_m, float) * gravity / (3.6 * np.asarray(particle_mass_g, float))
    return float(out) if np.ndim(out) == 0 else out


@dataclass(frozen=True)
class NominalBreakageEnergy:
    """Per size fraction: the mean breakage energy E0.5, its sample standard deviation and E0.95 (kWh/t)."""

    e50: float
    sigma: float
    e95: float
    n_particles: int


def nominal_breakage_energy(breakage_energies_kwh_t):
    """E0.5 = mean, sigma = sample standard deviation (n - 1), E0.95 = E0.5 + 2 sigma, kWh/t.

    The energies are those at which each particle of the set broke (Lvov & Chitalov 2021 Table 4 procedure).
    The paper's Table 5 sigma is the sample (n - 1) standard deviation: a test reproduces it.
    """
    e = np.asarray(breakage_energies_kwh_t, float)
    if e.ndim != 1 or e.size < 2:
        raise InputError("breakage_energies_kwh_t must hold at least two particle breakage energies")
    require_positive("breakage_energies_kwh_t", e)
    mean = float(e.mean())
    sigma = float(e.std(ddof=1))
    return NominalBreakageEnergy(mean, sigma, mean + 2.0 * sigma, int(e.size))


def drop_height_breakage_energy(weight_mass_kg, drop_heights_m, particle_mass_g, gravity=STANDARD_GRAVITY):
    """E0.5 from the mean drop height of the set, Q_w h_mean G / (3.6 Q_p), and per-particle energies.

    Returns (E0.5 of the mean height, NominalBreakageEnergy of the per-particle energies), kWh/t.
    The two E0.5 coincide when all particles of the set have the same mass.
    """
    h = np.asarray(drop_heights_m, float)
    m = np.broadcast_to(np.asarray(particle_mass_g, float), h.shape)
    e_mean_height = drop_weight_specific_energy(weight_mass_kg, float(h.mean()), float(m.mean()), gravity)
    per_particle = drop_weight_specific_energy(weight_mass_kg, h, m, gravity)
    return e_mean_height, nominal_breakage_energy(per_particle)


@dataclass(frozen=True)
class LogSizeLaw:
    """E(d) = a + b ln(d / 1 mm): the size dependence of the nominal breakage energy (kWh/t).

    Seed 001 Table 6 lists E0.95 at 5 to 122.5 mm obtained from the Table 5 dependence; a fit of
    this form to Table 5 reproduces them within 1.4 % (tests/breakage/test_useful_energy.py), where a
    power law misses by up to 50 %: the paper's dependence is logarithmic in size.
    """

    a: float
    b: float

    def __call__(self, size_mm):
        require_positive("size_mm", size_mm)
        out = self.a + self.b * np.log(np.asarray(size_mm, float))
        if np.any(out <= 0):
            raise InputError(f"the logarithmic size law gives a non-positive energy at size {size_mm!r} mm: outside its range")
        return float(out) if np.ndim(out) == 0 else out

    @classmethod
    def fit(cls, size_mm, energy_kwh_t):
        d = np.asarray(size_mm, float)
        e = np.asarray(energy_kwh_t, float)
        if d.size < 2 or np.unique(d).size < 2:
            raise InputError("fitting the size law needs energies at two or more sizes")
        require_positive("size_mm", d)
        b, a = np.polyfit(np.log(d), e, 1)
        return cls(float(a), float(b))


def useful_specific_power(specific_energy, cumulative_specific_power, nominal_energy):
    """W_u: the cumulative specific power (W/kg or kW/t) of impacts with specific energy above E0.95.

    ``specific_energy`` (increasing) and ``cumulative_specific_power`` (non-increasing: power from
    impacts of energy >= E) describe one size fraction's spectrum (Lvov & Chitalov 2021 Figure 13); the value at
    ``nominal_energy`` is interpolated linearly in log energy. W_s is the value at the lowest energy.
    Returns (W_u, W_s).
    """
    e = np.asarray(specific_energy, float)
    w = np.asarray(cumulative_specific_power, float)
    if e.shape != w.shape or e.size < 2:
        raise InputError("specific_energy and cumulative_specific_power must be 1-D arrays of equal length >= 2")
    require_positive("specific_energy", e)
    require_nonnegative("cumulative_specific_power", w)
    if np.any(np.diff(e) <= 0):
        raise InputError("specific_energy must be strictly increasing")
    if np.any(np.diff(w) > 1e-12 * max(w.max(), 1.0)):
        raise InputError("cumulative_specific_power must not increase with energy (it is a cumulative from above)")
    require_positive("nominal_energy", nominal_energy)
    w_u = float(np.interp(np.log(nominal_energy), np.log(e), w, left=w[0], right=0.0))
    return w_u, float(w[0])


def grinding_efficiency(useful_power, total_power, mass_fraction_percent):
    """E_en.gr = sum_j (W_u(j) / W_s(j)) gamma_j, %; also the per-fraction terms E_ij (%).

    gamma_j: mass share (%) of fraction j in the charge (all fractions of all ores sum to 100).
    Source: Lvov & Chitalov 2021, equation after Table 5; Table 6 gives 29.87 % for its charge.
    Returns (E_en.gr, E_ij array).
    """
    wu = np.asarray(useful_power, float)
    ws = np.asarray(total_power, float)
    g = np.asarray(mass_fraction_percent, float)
    if not (wu.shape == ws.shape == g.shape):
        raise InputError("useful_power, total_power and mass_fraction_percent must have the same shape")
    require_positive("total_power", ws)
    require_nonnegative("useful_power", wu)
    require_nonnegative("mass_fraction_percent", g)
    if np.any(wu > ws * (1 + 1e-12)):
        raise InputError("useful_power cannot exceed total_power in any fraction")
    terms = wu / ws * g
    return float(terms.sum()), terms
