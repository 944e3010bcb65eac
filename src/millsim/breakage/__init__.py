"""Ore breakage characteristics, independent of the DEM.

- fracture energy (Tavares & King 1998): :func:`breakage_probability`, :func:`fracture_energy_median`,
  :class:`FractureEnergyDistribution`;
- damage (Tavares & King 2002): :func:`damage`, :func:`weakened_fracture_energy`; incremental damage above an
  elastic threshold (Cleary & Morrison 2016): :func:`incremental_damage`;
- energy split between two bodies: :func:`energy_split_stiffness`, :func:`energy_split_mass`;
- progeny: :func:`t10_tavares`, :func:`t10_jk`, :class:`IncompleteBetaTn`, :class:`TabulatedTn`,
  :func:`appearance_function`, :func:`sample_fragments`;
- surface breakage: :func:`abrasion_mass_loss`, :func:`abrasion_appearance`, :func:`abrasion_shrinkage_rate`,
  :func:`superficial_abrasion_rate`;
- lab-test fitting: :func:`fit_fracture_energy`, :func:`fit_t10_tavares`, :func:`fit_t10_jk`;
- the Lvov-Chitalov useful-energy method: :func:`nominal_breakage_energy`, :func:`grinding_efficiency`;
- the ore library: :func:`load_ore`, :func:`list_ores`;
- breakage inside the DEM (a plug-in of the engine, imported on its own): :mod:`millsim.breakage.in_dem`.
"""

from millsim.breakage.damage import damage, damage_scalar, incremental_damage, weakened_fracture_energy
from millsim.breakage.energy_split import (
    compliance,
    compliance_share,
    contact_stiffness_modulus,
    energy_split_mass,
    energy_split_stiffness,
)
from millsim.breakage.fitting import e50_by_size, fit_fracture_energy, fit_ta, fit_t10_jk, fit_t10_tavares
from millsim.breakage.fracture_energy import (
    FractureEnergyDistribution,
    breakage_probability,
    fracture_energy_classes,
    fracture_energy_median,
    fracture_energy_quantile,
    median_broken_fracture_energy,
    sample_fracture_energy,
)
from millsim.breakage.ores import Ore, list_ores, load_ore
from millsim.breakage.progeny import (
    JK_DEFAULT_TN_TABLE,
    IncompleteBetaTn,
    TabulatedTn,
    appearance_function,
    progeny_cumulative,
    sample_fragments,
    t10_jk,
    t10_tavares,
)
from millsim.breakage.surface import (
    abrasion_appearance,
    abrasion_mass_loss,
    abrasion_shrinkage_rate,
    superficial_abrasion_rate,
    ta_from_tumbling_t10,
)
from millsim.breakage.useful_energy import (
    LogSizeLaw,
    NominalBreakageEnergy,
    drop_height_breakage_energy,
    drop_weight_specific_energy,
    grinding_efficiency,
    nominal_breakage_energy,
    useful_specific_power,
)

__all__ = [name for name in dir() if not name.startswith("_")]
