"""Empirical and semi-empirical mill power and charge-shape models, for cross-checking the DEM."""

from millsim.models.austin import austin_ball_mill_power, austin_sag_power
from millsim.models.drive import drive_input_power
from millsim.models.morrell import (
    MorrellPower,
    morrell_charge_angles,
    morrell_charge_density,
    morrell_cones_power,
    morrell_cylinder_power,
    morrell_gross_power,
    morrell_inner_charge_radius,
    morrell_net_power,
    morrell_no_load_power,
)
from millsim.models.power import (
    bond_rowland_power,
    bond_rowland_power_per_tonne,
    critical_speed_rpm,
    hogg_fuerstenau_power,
    segment_centroid_radius,
    segment_half_angle,
)

__all__ = ["MorrellPower", "austin_ball_mill_power", "austin_sag_power", "bond_rowland_power",
           "bond_rowland_power_per_tonne", "critical_speed_rpm", "drive_input_power", "hogg_fuerstenau_power",
           "morrell_charge_angles", "morrell_charge_density", "morrell_cones_power", "morrell_cylinder_power",
           "morrell_gross_power", "morrell_inner_charge_radius", "morrell_net_power", "morrell_no_load_power",
           "segment_centroid_radius", "segment_half_angle"]
