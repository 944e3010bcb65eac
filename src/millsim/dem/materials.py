"""Materials and contact-pair tables, and the contact model choice.

Per material: density (kg/m3), Young's modulus (Pa) and Poisson's ratio. Per material pair:
restitution, static friction and rolling friction (Lvov & Chitalov 2021 Table 2, the SAG breakage-energy study Table 2 style), and
optionally a fixed linear normal stiffness (N/m) for the linear laws. Walls are materials too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from millsim._validation import InputError
from millsim.dem.law_choice import LawChoice
from millsim.dem.layout import N_MODEL_PARAMS, P_ETA_ROLL, P_KT_RATIO, P_V_CHAR
from millsim.dem.registry import NORMAL_LAWS, ROLLING_LAWS
from millsim.dem.contact_laws import damping_ratio_from_restitution


@dataclass(frozen=True)
class Material:
    name: str
    density: float
    youngs_modulus: float
    poisson_ratio: float

    def __post_init__(self):
        for fname in ("density", "youngs_modulus"):
            v = getattr(self, fname)
            if not (v > 0 and math.isfinite(v)):
                raise InputError(f"material {self.name!r}: {fname} = {v!r} is invalid: it must be > 0 and finite")
        if not (-1.0 < self.poisson_ratio < 0.5):
            raise InputError(f"material {self.name!r}: poisson_ratio = {self.poisson_ratio!r} is invalid: "
                             "it must lie in (-1, 0.5)")

    @property
    def shear_modulus(self):
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


@dataclass(frozen=True)
class ContactPair:
    restitution: float
    friction: float
    rolling_friction: float = 0.0
    normal_stiffness: float = 0.0  # N/m; 0 = from the moduli (linear laws: LIGGGHTS hooke rule)

    def check(self, a, b):
        where = f"contact pair ({a}, {b})"
        if not (0.0 < self.restitution <= 1.0):
            raise InputError(f"{where}: restitution = {self.restitution!r} is invalid: it must lie in (0, 1]")
        if not (self.friction >= 0.0 and math.isfinite(self.friction)):
            raise InputError(f"{where}: friction = {self.friction!r} is invalid: it must be >= 0")
        if not (self.rolling_friction >= 0.0 and math.isfinite(self.rolling_friction)):
            raise InputError(f"{where}: rolling_friction = {self.rolling_friction!r} is invalid: it must be >= 0")
        if not (self.normal_stiffness >= 0.0 and math.isfinite(self.normal_stiffness)):
            raise InputError(f"{where}: normal_stiffness = {self.normal_stiffness!r} is invalid: it must be >= 0 (N/m)")


@dataclass
class ContactModel:
    """Which laws act at every contact.

    normal: "hertz" (Hertz-Mindlin no-slip), "linear" (spring-dashpot) or "hysteretic" (Walton-Braun).
    rolling: "none", "cdt", "epsd" or "epsd2" (the default: charges in mills roll). tangential_stiffness_ratio: k_t/k_n of the linear laws.
    characteristic_velocity: impact speed (m/s) that sets a linear stiffness from the moduli when a
    pair gives none (LIGGGHTS hooke). rolling_damping: EPSD viscous ratio eta_r. limit_force: no
    attractive normal force. damping: "exact" calibrates the damping ratio so that a head-on impact
    gives the pair's restitution exactly for the chosen law and clipping (see
    :func:`~millsim.dem.contact_laws.damping_ratio_for_restitution`); "liggghts" uses the closed-form
    beta = ln e / sqrt(ln^2 e + pi^2) as EDEM and LIGGGHTS do (Hertz then rebounds about 5 % faster
    at e = 0.6), for like-with-like comparisons. wall_rolling: "relative" resists the spin relative to
    the wall (omega_i - Omega_wall, frame independent); "absolute" resists the particle's own spin, as
    LIGGGHTS 3.8 does at mesh walls (surface_model_default.h), which brakes a particle carried round
    with a rotating liner. tangential_cap: "coulomb" caps spring plus dashpot at mu F_n (a sliding
    spring holds the capped force); "liggghts" caps the spring alone and adds the dashpot only while
    the contact sticks, as LIGGGHTS 3.8 does (F_t may then exceed mu F_n).
    """

    normal: str = "hertz"
    rolling: str = "epsd2"
    tangential_stiffness_ratio: float = 2.0 / 7.0
    characteristic_velocity: float = 1.0
    rolling_damping: float = 0.3
    limit_force: bool = True
    damping: str = "exact"
    wall_rolling: str = "relative"
    tangential_cap: str = "coulomb"

    def __post_init__(self):
        if self.tangential_cap not in ("coulomb", "liggghts"):
            raise InputError(f"tangential_cap = {self.tangential_cap!r} is invalid: choose 'coulomb' (|F_t| <= mu F_n, "
                             "spring plus dashpot) or 'liggghts' (the spring alone is capped)")
        if self.wall_rolling not in ("relative", "absolute"):
            raise InputError(f"wall_rolling = {self.wall_rolling!r} is invalid: choose 'relative' (rolling resistance "
                             "on the spin relative to the wall) or 'absolute' (on the particle's own spin, as LIGGGHTS)")
        if self.damping not in ("exact", "liggghts"):
            raise InputError(f"damping = {self.damping!r} is invalid: choose 'exact' (restitution in = restitution out) "
                             "or 'liggghts' (the closed-form beta of EDEM/LIGGGHTS)")
        if self.normal not in NORMAL_LAWS:
            raise InputError(f"normal = {self.normal!r} is invalid: choose one of {sorted(NORMAL_LAWS)}")
        if self.rolling not in ROLLING_LAWS:
            raise InputError(f"rolling = {self.rolling!r} is invalid: choose one of {sorted(ROLLING_LAWS)}")
        if not self.tangential_stiffness_ratio > 0:
            raise InputError("tangential_stiffness_ratio must be > 0")
        if not self.characteristic_velocity > 0:
            raise InputError("characteristic_velocity must be > 0 (m/s)")
        if not self.rolling_damping >= 0:
            raise InputError("rolling_damping must be >= 0")

    def as_array(self):
        """The laws' numerical parameters (layout.P_*)."""
        p = np.zeros(N_MODEL_PARAMS)
        p[P_KT_RATIO] = self.tangential_stiffness_ratio
        p[P_V_CHAR] = self.characteristic_velocity
        p[P_ETA_ROLL] = self.rolling_damping
        return p

    def law_choice(self):
        """Which laws act, as the kernels are compiled for them (millsim.dem.law_choice)."""
        return LawChoice(NORMAL_LAWS[self.normal].code, ROLLING_LAWS[self.rolling].code,
                         self.tangential_cap == "liggghts", bool(self.limit_force), self.wall_rolling == "absolute")


@dataclass
class Materials:
    """Named materials and the table of contact pairs between them."""

    materials: dict = field(default_factory=dict)
    pairs: dict = field(default_factory=dict)

    def add(self, name, density, youngs_modulus, poisson_ratio):
        if name in self.materials:
            raise InputError(f"material {name!r} is defined twice")
        self.materials[name] = Material(name, float(density), float(youngs_modulus), float(poisson_ratio))
        return self

    def set_pair(self, a, b, restitution, friction, rolling_friction=0.0, normal_stiffness=0.0):
        pair = ContactPair(float(restitution), float(friction), float(rolling_friction), float(normal_stiffness))
        pair.check(a, b)
        self.pairs[frozenset((a, b))] = pair
        return self

    def index(self, name):
        try:
            return list(self.materials).index(name)
        except ValueError:
            raise InputError(f"material {name!r} is not defined; defined: {', '.join(self.materials) or 'none'}") from None

    def check_pairs(self, particle_materials, wall_materials=()):
        """Every pair of particle materials, and every particle-wall pair, needs a contact pair;
        pairs must name defined materials."""
        for key in self.pairs:
            for m in key:
                if m not in self.materials:
                    raise InputError(f"contact pair {tuple(sorted(key))} names material {m!r}, which is never defined")
        parts = sorted(set(particle_materials))
        needed = [(a, b) for i, a in enumerate(parts) for b in parts[i:]]
        needed += [(a, w) for a in parts for w in sorted(set(wall_materials))]
        for a, b in needed:
            if frozenset((a, b)) not in self.pairs:
                raise InputError(f"no contact pair is defined for materials ({a}, {b}): call set_pair({a!r}, {b!r}, ...)")

    def tables(self, contact=None):
        """Arrays indexed by material pair: gamma_d, restitution, friction, rolling friction, stiffness."""
        names = list(self.materials)
        n = len(names)
        rest = np.ones((n, n))
        mu = np.zeros((n, n))
        mur = np.zeros((n, n))
        kn = np.zeros((n, n))
        gamma = np.zeros((n, n))
        for a in range(n):
            for b in range(n):
                pair = self.pairs.get(frozenset((names[a], names[b])))
                if pair is None:
                    continue
                rest[a, b] = pair.restitution
                mu[a, b] = pair.friction
                mur[a, b] = pair.rolling_friction
                kn[a, b] = pair.normal_stiffness
                if contact is None:
                    gamma[a, b] = damping_ratio_from_restitution(pair.restitution)
                else:
                    gamma[a, b] = NORMAL_LAWS[contact.normal].damping_ratio(pair.restitution, contact.damping,
                                                                           contact.limit_force)
        return gamma, rest, mu, mur, kn

    def property_arrays(self):
        mats = list(self.materials.values())
        return (np.array([m.density for m in mats]), np.array([m.youngs_modulus for m in mats]),
                np.array([m.poisson_ratio for m in mats]))
