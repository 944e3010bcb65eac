"""How the energy of a two-body collision is shared between the bodies, for breakage."""

from __future__ import annotations

import numpy as np
from numba import njit, vectorize

from millsim._validation import require_nonnegative, require_positive, require_range


def contact_stiffness_modulus(youngs_modulus, poisson_ratio):
    """k = Y / (1 - nu^2), Pa: the plane-strain modulus that sets a body's share of a Hertzian contact."""
    require_positive("youngs_modulus", youngs_modulus)
    require_range("poisson_ratio", poisson_ratio, -1.0, 0.5, low_open=True, high_open=True)
    return np.asarray(youngs_modulus, float) / (1.0 - np.asarray(poisson_ratio, float) ** 2)


@njit(cache=True, inline="always")
def compliance_share(compliance_1, compliance_2):
    """Body 1's share c_1/(c_1 + c_2) of a collision's energy, c = (1 - nu^2)/Y its compliance (1/Pa; 0 rigid);
    two rigid bodies share equally. njit scalar kernel shared by :func:`energy_split_stiffness` and the DEM."""
    total = compliance_1 + compliance_2
    if total > 0.0:
        return compliance_1 / total
    return 0.5


def compliance(youngs_modulus, poisson_ratio):
    """c = (1 - nu^2)/Y, 1/Pa: the compliance that sets a body's share of a collision's energy (0 when Y = inf)."""
    return (1.0 - np.asarray(poisson_ratio, float) ** 2) / np.asarray(youngs_modulus, float)


def energy_split_stiffness(energy, youngs_1, poisson_1, youngs_2, poisson_2):
    """Split a collision energy E (J) between two bodies by stiffness: E_1 = E k_2/(k_1 + k_2).

    Bodies behave as springs in series, so each stores energy in proportion to its compliance;
    k = Y/(1 - nu^2). A rigid wall (Y = inf) gives the whole energy to the particle (element-wise,
    so arrays may mix particle pairs and walls; two rigid bodies share equally).
    Use the real elastic moduli even where the DEM contact stiffness was softened.
    Source: Tavares & King (2002); Tavares & Carvalho (2009); EDEM help, Tavares UFRJ model.
    Returns (E_1, E_2) in J.
    """
    require_nonnegative("energy", energy)
    e = np.asarray(energy, float)
    for k, y, nu in ((1, youngs_1, poisson_1), (2, youngs_2, poisson_2)):
        require_positive(f"youngs_modulus_{k}", y, allow_inf=True)
        require_range(f"poisson_ratio_{k}", nu, -1.0, 0.5, low_open=True, high_open=True)
    share_1 = _compliance_share_ufunc(*np.broadcast_arrays(compliance(youngs_1, poisson_1),
                                                            compliance(youngs_2, poisson_2)))
    return e * share_1, e * (1.0 - share_1)


@vectorize(["float64(float64, float64)"], cache=True)
def _compliance_share_ufunc(compliance_1, compliance_2):
    return compliance_share(compliance_1, compliance_2)


def energy_split_mass(energy, mass_1, mass_2):
    """Split a collision energy E (J) in proportion to mass, E_i = E m_i/(m_1 + m_2), J.

    Both bodies then take the same specific energy E/(m_1 + m_2) (J/kg). This is the rule that
    assigns a collision's specific energy to the pair as a whole; a wall (mass inf) takes nothing
    and leaves the whole energy to the particle (element-wise).
    Returns (E_1, E_2) in J.
    """
    require_nonnegative("energy", energy)
    require_positive("mass_1", mass_1)
    require_positive("mass_2", mass_2, allow_inf=True)
    e = np.asarray(energy, float)
    m1, m2 = np.broadcast_arrays(np.asarray(mass_1, float), np.asarray(mass_2, float))
    wall = np.isinf(m2)
    share_1 = np.where(wall, 1.0, m1 / np.where(wall, 1.0, m1 + m2))
    return e * share_1, e * (1.0 - share_1)
