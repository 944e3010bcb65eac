"""The empirical power models beside a DEM run of a mill case, for the whole mill (kW)."""

from __future__ import annotations

import math

from millsim.models.austin import austin_ball_mill_power, austin_sag_power
from millsim.models.morrell import (
    MORRELL_K,
    morrell_charge_density,
    morrell_gross_power,
    morrell_net_power,
    morrell_no_load_power,
)
from millsim.models.power import bond_rowland_power, critical_speed, hogg_fuerstenau_power


def empirical_power_checks(case, ball_filling, ore_filling, charge_mass_kg, ball_mass_kg, com_angle_deg, dem_kw):
    """Morrell (1996) C-model, Austin (1990) SAG or ball-mill power, Bond/Rowland (1972) and Hogg and
    Fuerstenau (1972) for ``case`` at its achieved fillings.

    ``charge_mass_kg`` and ``ball_mass_kg`` are for the whole mill; ``com_angle_deg`` is the angle of the
    charge's centre of mass from the vertical (the DEM's, for Hogg-Fuerstenau); ``dem_kw`` is the DEM's net
    power of the whole mill. The DEM is compared with Morrell's belly power when it simulates a periodic
    slice and with belly and cones when it simulates the whole mill with its cone ends.
    """
    mill, charge = case.mill, case.charge
    j_b, j_o = ball_filling, ore_filling
    j_t = j_b + j_o
    omega = abs(case.angular_speed())
    # the empirical models take the share of the critical speed of the inside-liner diameter
    phi = omega / critical_speed(mill.diameter)
    rho_b = case.materials[charge.ball_material].density if j_b > 0 else 7800.0
    rho_o = case.materials[charge.ore_material].density if j_o > 0 else rho_b
    rho_c = morrell_charge_density(j_t, j_b, rho_o, rho_b, charge.porosity)
    cones = dict(cone_length=mill.cone_length, trunnion_diameter=mill.trunnion_diameter) if mill.has_cones else {}
    belly = morrell_net_power(mill.diameter, mill.length, j_t, min(phi, 1.5), rho_c)
    whole = morrell_net_power(mill.diameter, mill.length, j_t, min(phi, 1.5), rho_c, **cones)
    no_load = morrell_no_load_power(mill.diameter, mill.length, min(phi, 1.5), cones.get("cone_length", 0.0))
    simulated_cones = mill.has_cones and mill.slice_length is None
    compare = whole.net_w if simulated_cones else belly.net_w
    out = {"speed_fraction_critical_inside_liner": phi,
           "total_filling": j_t,
           "dem_centre_of_mass_angle_deg": com_angle_deg,
           "hogg_fuerstenau_kw": hogg_fuerstenau_power(charge_mass_kg, mill.diameter / 2, j_t, omega,
                                                       min(max(com_angle_deg, 0.0), 90.0)) / 1000.0,
           "morrell_toe_deg": math.degrees(belly.toe_rad), "morrell_shoulder_deg": math.degrees(belly.shoulder_rad),
           "morrell_inner_radius_m": belly.inner_radius_m,
           "morrell_charge_density_kg_m3": rho_c,
           "morrell_belly_kw": belly.cylinder_w / 1000.0,
           "morrell_cones_kw": whole.cones_w / 1000.0,
           "morrell_net_kw": whole.net_w / 1000.0,
           "morrell_no_load_kw": no_load / 1000.0,
           "morrell_gross_kw": morrell_gross_power(whole.net_w, no_load) / 1000.0,
           "dem_over_morrell": dem_kw / (compare / 1000.0),
           # what Morrell's gross power gives the charge: P_gross - P_no-load = k P_net (k = 1.26)
           "morrell_charge_power_kw": MORRELL_K * compare / 1000.0,
           "dem_over_morrell_charge_power": dem_kw / (MORRELL_K * compare / 1000.0),
           "dem_compared_with": "morrell_net_kw" if simulated_cones else "morrell_belly_kw"}
    if phi < 1.0:
        if j_o > 0:
            out["austin_sag_kw"] = austin_sag_power(mill.diameter, mill.length, j_t, j_b, phi, rho_o, rho_b,
                                                    porosity=charge.porosity) / 1000.0
        else:
            out["austin_ball_mill_kw"] = austin_ball_mill_power(mill.diameter, mill.length, j_b, phi, rho_b) / 1000.0
            out["bond_rowland_kw"] = bond_rowland_power(ball_mass_kg, mill.diameter, j_b, phi,
                                                        1000 * max(charge.ball_sizes)) / 1000.0
    return out
