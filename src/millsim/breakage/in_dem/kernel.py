"""The collisions a block of DEM steps ended, taken up by the rocks that were in them: damage, breakage, shear.

One serial pass over the event rows in the order the engine wrote them (each rock's collisions in time order),
so a rock's fracture energy falls collision by collision as the damage law says. Rows: the engine's event
columns (millsim.dem.events). Energies in J, specific energies in J/kg.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from millsim.breakage.damage import damage_scalar, incremental_damage_scalar
from millsim.breakage.energy_split import compliance_share
from millsim.dem.layout import EV_E_LOADING, EV_E_NORMAL, EV_E_ROLLING, EV_E_TANGENTIAL, EV_I, EV_J

# which energy of a collision stresses the bodies
ENERGY_LOADING, ENERGY_NORMAL, ENERGY_DISSIPATED = 0, 1, 2
# how it is shared between the two bodies
SPLIT_STIFFNESS, SPLIT_MASS = 0, 1
# damage models
DAMAGE_TAVARES, DAMAGE_INCREMENTAL = 0, 1
# outcome counters: [outcome, contact class]; contact classes of a rock's collision
OUT_BELOW_MINIMUM, OUT_DAMAGED, OUT_BROKEN = 0, 1, 2
N_OUTCOMES = 3
CLASS_ROCK_ROCK, CLASS_ROCK_BALL, CLASS_ROCK_WALL = 0, 1, 2
N_CLASSES = 3


@njit(cache=True)
def absorb_collisions(events, row_of_id, mass, material, particle_type, ore_of_row, ball_type, compliance,
                      wall_material, energy_measure, split, minimum_energy_j, absorption_efficiency, damage_model,
                      gamma, elastic_threshold, fracture_energy, initial_fracture_energy, damage, excess_energy,
                      breakage_energy, shear_energy, counts):
    """Apply the collisions ``events`` to the rocks in them.

    For each collision and each breakable body in it (``ore_of_row`` > 0, not broken yet): its share of the
    collision's energy (``split``: by compliance, E_1 = E c_1/(c_1 + c_2), a wall's material included, or by
    mass, E_1 = E m_1/(m_1 + m_2), a wall giving all to the body) times ``absorption_efficiency``; below
    ``minimum_energy_j`` nothing happens. Else, with e that energy over the body's mass:

    - Tavares (``DAMAGE_TAVARES``): e >= E (the current fracture energy) breaks it; below, D solves the damage
      equation (:func:`~millsim.breakage.damage_scalar`) and E becomes E (1 - D); ``damage`` holds 1 - E/E_0;
    - incremental (``DAMAGE_INCREMENTAL``): ``damage`` grows by (e - E_0)/E_b (E_b: the body's fracture energy
      at insertion), ``excess_energy`` by e - E_0, ``fracture_energy`` becomes what it can still take above the
      threshold, E_b (1 - D), and the body breaks once the damage reaches 1.

    A broken body's ``breakage_energy`` is the specific energy that broke it (Tavares) or its summed energy
    above the threshold (incremental); later collisions in the same pass pass it by. Each body also sums its
    share of the collision's tangential dissipation in ``shear_energy`` (J, for abrasion). ``counts[outcome,
    class]`` counts what happened. Rows whose particles are no longer there (``row_of_id`` -1) are skipped.
    """
    n_ids = row_of_id.size
    for k in range(events.shape[0]):
        if energy_measure == ENERGY_LOADING:
            energy = events[k, EV_E_LOADING]
        elif energy_measure == ENERGY_NORMAL:
            energy = events[k, EV_E_NORMAL]
        else:
            energy = events[k, EV_E_NORMAL] + events[k, EV_E_TANGENTIAL] + events[k, EV_E_ROLLING]
        shear = events[k, EV_E_TANGENTIAL]
        pid_i = int(events[k, EV_I])
        pid_j = int(events[k, EV_J])
        a = row_of_id[pid_i] if 0 <= pid_i < n_ids else -1
        if a < 0:
            continue
        wall = pid_j < 0
        b = -1
        if not wall:
            b = row_of_id[pid_j] if pid_j < n_ids else -1
            if b < 0:
                continue
        for side in range(2):
            me = a if side == 0 else b
            if me < 0:
                continue
            ore = ore_of_row[me]
            if ore <= 0 or breakage_energy[me] > 0.0:
                continue
            other = b if side == 0 else a
            # the contact class seen from this rock, and its share of the energy
            if other < 0:
                cls = CLASS_ROCK_WALL
                c_other = compliance[wall_material[-1 - pid_j]]
                m_other = np.inf
            else:
                cls = CLASS_ROCK_BALL if particle_type[other] == ball_type else CLASS_ROCK_ROCK
                c_other = compliance[material[other]]
                m_other = mass[other]
            if split == SPLIT_STIFFNESS:
                share = compliance_share(compliance[material[me]], c_other)
            else:
                share = 1.0 if other < 0 else mass[me] / (mass[me] + m_other)
            shear_energy[me] += share * shear
            taken = share * energy * absorption_efficiency
            if taken < minimum_energy_j:
                counts[OUT_BELOW_MINIMUM, cls] += 1
                continue
            e = taken / mass[me]
            if damage_model == DAMAGE_TAVARES:
                if e >= fracture_energy[me]:
                    breakage_energy[me] = e
                    counts[OUT_BROKEN, cls] += 1
                else:
                    d = damage_scalar(e, fracture_energy[me], gamma[ore - 1])
                    fracture_energy[me] *= 1.0 - d
                    damage[me] = 1.0 - fracture_energy[me] / initial_fracture_energy[me]
                    counts[OUT_DAMAGED, cls] += 1
            else:
                dd = incremental_damage_scalar(e, elastic_threshold[ore - 1], initial_fracture_energy[me])
                if dd <= 0.0:
                    counts[OUT_BELOW_MINIMUM, cls] += 1
                    continue
                damage[me] += dd
                excess_energy[me] += e - elastic_threshold[ore - 1]
                fracture_energy[me] = initial_fracture_energy[me] * max(1.0 - damage[me], 0.0)
                if damage[me] >= 1.0:
                    breakage_energy[me] = excess_energy[me]
                    counts[OUT_BROKEN, cls] += 1
                else:
                    counts[OUT_DAMAGED, cls] += 1
