"""What breakage inside the DEM is told: each breakable material's ore, and the choices of the method."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from millsim._validation import InputError
from millsim.breakage.fracture_energy import FractureEnergyDistribution

ENERGY_MEASURES = ("loading", "normal", "dissipated")
SPLITS = ("stiffness", "mass")
DAMAGE_MODELS = ("tavares", "incremental")


@dataclass(frozen=True)
class MaterialBreakage:
    """The breakage characteristics of one breakable material: the Tavares fracture-energy distribution, the
    damage constant gamma, A and b' of t10, the elastic threshold E_0 of incremental damage (J/kg) and the
    abrasion rate k_a (kg of surface worn off per J of shear energy the rock takes)."""

    material: str
    distribution: FractureEnergyDistribution
    gamma: float
    a_max: float
    b_prime: float
    elastic_threshold: float = 0.0
    abrasion_rate: float = 0.0

    def __post_init__(self):
        for name, value in (("gamma", self.gamma), ("A", self.a_max), ("b_prime", self.b_prime)):
            if not (value > 0 and math.isfinite(value)):
                raise InputError(f"breakage ore of {self.material!r}: {name} = {value!r} is invalid: it must be > 0")
        if not (self.elastic_threshold >= 0 and math.isfinite(self.elastic_threshold)):
            raise InputError(f"breakage.elastic_threshold = {self.elastic_threshold!r} is invalid: it must be >= 0 "
                             "(J/kg)")
        if not (self.abrasion_rate >= 0 and math.isfinite(self.abrasion_rate)):
            raise InputError(f"breakage.abrasion_rate = {self.abrasion_rate!r} is invalid: it must be >= 0 (kg/J)")

    @classmethod
    def from_library(cls, material, ore_name, elastic_threshold=0.0, abrasion_rate=0.0):
        """The ore ``ore_name`` of the breakage library (or an ore TOML file) for ``material``; it must have a
        [tavares] table."""
        from millsim.breakage.ores import load_ore

        ore = load_ore(ore_name)
        if ore.tavares is None:
            raise InputError(f"breakage.ores.{material} = {ore_name!r}: the ore has no [tavares] table (fracture "
                             f"energy, gamma, A, b_prime), which breakage inside the DEM needs")
        t = ore.tavares
        return cls(material, t.distribution(), t.gamma, t.A, t.b_prime, elastic_threshold, abrasion_rate)


@dataclass(frozen=True)
class BreakageSettings:
    """Breakage inside the DEM (:class:`~millsim.breakage.in_dem.DemBreakage`).

    ores: one :class:`MaterialBreakage` per breakable material.
    min_fragment_size_m: fragments (and worn rocks) below this diameter leave the DEM for the fines account.
    energy_measure: which energy of a collision stresses the bodies: ``loading``, the work done on the contact up
        to its largest overlap (the energy the bodies hold when most deformed, what a drop-weight test's impact
        energy measures); ``normal``, the normal dissipation; ``dissipated``, all the dissipation.
    split: how that energy is shared: ``stiffness`` (by compliance, (1 - nu^2)/Y, of the materials' real moduli
        ``moduli`` where given, else the DEM's) or ``mass``.
    damage_model: ``tavares`` (Tavares & King 2002, seed 002 eq. 4) or ``incremental`` (Cleary & Morrison, seed 004).
    minimum_energy_j: collision energies a body takes below this do nothing (seed 002 Table 1: 1e-4 J).
    absorption_efficiency: the factor e of seed 002 eq. 4 on the energy a body takes.
    qualified_size_m: the summary's qualified mass is what lies below this size (seed 002: 25 mm).
    interval_s: simulated time between two applications of the broken rocks' replacement and of abrasion.
    moduli: material -> (Young's modulus Pa, Poisson ratio) for the split by stiffness.
    seed: of the fracture energies and the fragments.
    """

    ores: dict
    min_fragment_size_m: float
    energy_measure: str = "loading"
    split: str = "stiffness"
    damage_model: str = "tavares"
    minimum_energy_j: float = 1e-4
    absorption_efficiency: float = 1.0
    qualified_size_m: float = 0.025
    interval_s: float = 0.01
    moduli: dict = field(default_factory=dict)
    seed: int = 0

    def __post_init__(self):
        if not self.ores:
            raise InputError("breakage.ores is empty: name the ore of each breakable material")
        for name, value, choices in (("energy_measure", self.energy_measure, ENERGY_MEASURES),
                                     ("split", self.split, SPLITS), ("damage_model", self.damage_model, DAMAGE_MODELS)):
            if value not in choices:
                raise InputError(f"breakage.{name} = {value!r} is invalid: choose one of {list(choices)}")
        for name, value, low in (("min_fragment_size", self.min_fragment_size_m, 0.0),
                                 ("qualified_size", self.qualified_size_m, 0.0), ("interval", self.interval_s, 0.0)):
            if not (value > low and math.isfinite(value)):
                raise InputError(f"breakage.{name} = {value!r} is invalid: it must be > 0")
        if not (self.minimum_energy_j >= 0 and math.isfinite(self.minimum_energy_j)):
            raise InputError(f"breakage.minimum_energy = {self.minimum_energy_j!r} is invalid: it must be >= 0 (J)")
        if not 0 < self.absorption_efficiency <= 1:
            raise InputError(f"breakage.absorption_efficiency = {self.absorption_efficiency!r} is invalid: it must "
                             "lie in (0, 1]")
