"""What a rock broken inside the DEM is replaced by: the t10 of its breakage, its fragments' places and motion."""

from __future__ import annotations

import numpy as np

from millsim.breakage.fracture_energy import FractureEnergyDistribution
from millsim.breakage.progeny import t10_tavares


def breakage_t10(specific_energy, size_mm, distribution: FractureEnergyDistribution, a_max, b_prime, damage=0.0):
    """t10 (%) of a rock of ``size_mm`` broken by specific energy E (J/kg): t10 = A [1 - exp(-b' E / E50b)] with
    E50b the median fracture energy of the rocks that energy breaks, E50 exp[sqrt(2) sigma erfinv(P(E) - 1)].

    A rock with damage D belongs to a population whose fracture energies are all (1 - D) times the pristine ones
    (Tavares & King 2002: damage scales the fracture energy), so its E50b is (1 - D) E50b(E / (1 - D)): a damaged
    rock broken by a weak blow breaks as mildly as a pristine one broken at its own fracture energy.
    Source: the SAG breakage-energy study (seed 002) eqs. 5 and 6; Tavares (2009).
    """
    intact = 1.0 - float(damage)
    if not 0.0 < intact <= 1.0:
        raise ValueError(f"damage = {damage!r} must lie in [0, 1)")
    e50b = intact * distribution.median_broken(specific_energy / intact, size_mm)
    if not e50b > 0.0:  # P(E) below what floating point resolves: E / E50b is unbounded
        return float(a_max)
    return t10_tavares(specific_energy, e50b, a_max, b_prime)


def place_fragments(center, parent_radius, radii, rng, obstacle_offsets, obstacle_radii, tolerance,
                    clearance=None, tries=64):
    """Places for spheres of ``radii`` (largest first) inside a sphere of ``parent_radius`` about ``center``.

    Each fragment tries ``tries`` points in the ball of radius R - r about the centre (half of them on its
    surface, where a fragment touches the parent's surface and leaves the middle to the others) and takes
    the first at which it overlaps no obstacle (``obstacle_offsets`` from the centre with ``obstacle_radii``,
    the fragments placed before it included) by more than ``tolerance`` of the smaller radius, and at which
    ``clearance(points, radius)`` (how far it would reach into a wall, m) is at most ``tolerance`` of its
    radius. Returns the (n, 3) offsets from the centre, NaN for fragments that found no place, and the largest
    overlap taken (fraction of the smaller radius, 0 when none).
    """
    radii = np.asarray(radii, float)
    offsets = np.full((radii.size, 3), np.nan)
    obs_x = [np.asarray(obstacle_offsets, float).reshape(-1, 3)]
    obs_r = [np.asarray(obstacle_radii, float).ravel()]
    worst = 0.0
    for k in np.argsort(-radii, kind="stable"):
        r = radii[k]
        reach = max(parent_radius - r, 0.0)
        direction = rng.normal(size=(tries, 3))
        direction /= np.maximum(np.linalg.norm(direction, axis=1), 1e-300)[:, None]
        # half the points on the inner sphere the fragment can reach (touching the parent's surface, which
        # leaves the middle to the next ones), half anywhere in the ball
        depth = rng.random(tries) ** (1.0 / 3.0)
        depth[: tries // 2] = 1.0
        points = direction * (reach * depth)[:, None]
        xs, rs = np.vstack(obs_x), np.concatenate(obs_r)
        ratio = np.zeros(tries)
        if rs.size:
            gap = np.linalg.norm(points[:, None, :] - xs[None, :, :], axis=2) - r - rs[None, :]
            ratio = np.max(-gap / np.minimum(r, rs)[None, :], axis=1)
        ok = ratio <= tolerance
        if clearance is not None and ok.any():
            ok &= clearance(points + center, r) <= tolerance * r
        if not ok.any():
            continue
        first = int(np.argmax(ok))
        offsets[k] = points[first]
        worst = max(worst, float(ratio[first]))
        obs_x.append(points[first][None, :])
        obs_r.append(np.array([r]))
    return offsets, max(worst, 0.0)


def fragment_velocities(velocity, angular_velocity, offsets, masses, parent_inertia, fragment_inertia):
    """Velocities and spins of fragments cut out of a parent moving with ``velocity`` and spinning at
    ``angular_velocity``: v_k = v + s omega x (x_k - x_bar), spin s omega, x_bar the fragments' centre of mass.

    The omega x (x_k - x_bar) terms sum to zero with the masses, so the fragments carry m v exactly; s <= 1 is
    the largest factor at which their rotational energy, sum of 1/2 m_k |omega x (x_k - x_bar)|^2 + 1/2 I_k
    omega^2, does not exceed the parent's 1/2 I omega^2: the replacement adds no kinetic energy. Returns
    (velocities (n, 3), spins (n, 3), s).
    """
    masses = np.asarray(masses, float)
    offsets = np.asarray(offsets, float).reshape(-1, 3)
    v, w = np.asarray(velocity, float), np.asarray(angular_velocity, float)
    if masses.size == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), 1.0
    x_bar = masses @ offsets / masses.sum()
    orbit = np.cross(w, offsets - x_bar)
    rot_after = 0.5 * np.sum(masses * np.sum(orbit**2, axis=1)) + 0.5 * np.sum(fragment_inertia) * float(w @ w)
    rot_before = 0.5 * parent_inertia * float(w @ w)
    s = 1.0 if rot_after <= rot_before else float(np.sqrt(rot_before / rot_after))
    return v + s * orbit, np.tile(s * w, (masses.size, 1)), s
