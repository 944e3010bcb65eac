"""Charge generation: how many balls and rocks make the requested bed fillings, and where they start."""

from __future__ import annotations

import math

import numpy as np

from millsim._validation import InputError, require_range
from millsim.models.power import segment_half_angle


def bed_solid_volume(filling, porosity, diameter, length):
    """Solid volume (m3) of a bed filling ``filling`` of a drum of inside diameter D and length L: J (1 - e) pi D^2 L / 4."""
    return filling * (1.0 - porosity) * math.pi * diameter**2 / 4.0 * length


def ball_counts(solid_volume, sizes, mass_fractions):
    """Number of balls of each size whose volumes share ``solid_volume`` by the given mass fractions (one material)."""
    sizes = np.asarray(sizes, float)
    f = np.asarray(mass_fractions, float)
    return np.rint(solid_volume * f / (math.pi * sizes**3 / 6.0)).astype(np.int64)


def seasoned_ball_charge(makeup_size, discard_size, n_classes=4, wear_exponent=2.0):
    """Equilibrium ("seasoned") ball charge from one make-up size: class diameters (m) and mass fractions.

    Balls added at D wear until they leave at d_0. If each ball loses mass at a rate proportional to
    d^Delta (Delta = 2, the surface-area law of Bond 1958 and Austin, Klimpel & Luckie 1984: a
    constant rate of diameter loss), the steady number of balls per unit diameter goes as d^(2 - Delta),
    and the mass finer than d is F(d) = (d^m - d_0^m)/(D^m - d_0^m), m = 6 - Delta (= 4).
    Classes have equal size ratios; each is represented by the diameter of its mean ball mass.
    """
    if not 0 < discard_size < makeup_size:
        raise InputError(f"seasoned charge: need makeup_ball_size > discard_ball_size > 0 (got {makeup_size!r} and "
                         f"{discard_size!r} m)")
    if not 0 <= wear_exponent < 5:
        raise InputError(f"wear_exponent = {wear_exponent!r} is invalid: it must lie in [0, 5)")
    m = 6.0 - wear_exponent
    edges = np.geomspace(discard_size, makeup_size, int(n_classes) + 1)
    cum = (edges**m - discard_size**m) / (makeup_size**m - discard_size**m)
    fractions = np.diff(cum)
    k = 3.0 - wear_exponent  # number density ~ d^(2 - Delta): mean d^3 over the class
    lo, hi = edges[:-1], edges[1:]
    mean_d3 = (hi ** (k + 3) - lo ** (k + 3)) / (k + 3) / ((hi**k - lo**k) / k if k != 0 else np.log(hi / lo))
    return mean_d3 ** (1.0 / 3.0), fractions


def rock_sizes_equal_mass_per_log_size(solid_volume, smallest, largest, rng):
    """Rock diameters (m) of total volume ``solid_volume`` with equal mass in every log-size interval.

    Equal mass per log size means a number density dN/dd ~ d^-4 between the bounds, drawn by
    inverse-transform sampling until the volume is reached (within one rock).
    """
    if smallest == largest:
        n = int(round(solid_volume / (math.pi * smallest**3 / 6.0)))
        return np.full(n, float(smallest))
    sizes, vol = [], 0.0
    while vol < solid_volume:
        u = rng.random(4096)
        d = (smallest**-3 - u * (smallest**-3 - largest**-3)) ** (-1.0 / 3.0)
        sizes.append(d)
        vol += float(np.sum(math.pi * d**3 / 6.0))
    sizes = np.concatenate(sizes)
    cum = np.cumsum(math.pi * sizes**3 / 6.0)
    return sizes[: np.searchsorted(cum, solid_volume) + 1]


def _points_in_disc_below(rho_max, y_top, rng, max_tries=64):
    """One uniform point per body in the disc |(x, y)| <= rho_max[i] with y <= y_top[i] (rejection in the bounding box)."""
    n = rho_max.size
    top = np.clip(y_top, -rho_max, rho_max)
    out = np.zeros((n, 2))
    todo = np.arange(n)
    for _ in range(max_tries):
        x = rho_max[todo] * (2.0 * rng.random(todo.size) - 1.0)
        y = -rho_max[todo] + (top[todo] + rho_max[todo]) * rng.random(todo.size)
        inside = x * x + y * y <= rho_max[todo] ** 2
        out[todo[inside]] = np.c_[x[inside], y[inside]]
        todo = todo[~inside]
        if not todo.size:
            break
    out[todo] = np.c_[np.zeros(todo.size), -rho_max[todo]]  # a sliver of room only: the lowest point
    return out


def place_randomly(diam, r_inner, length, rng, periodic=True, batch=2000, max_rounds=2000, loose_packing=0.3):
    """Non-overlapping random positions (x, y, z) inside radius ``r_inner`` of the z axis, largest first.

    Candidates are drawn in batches of similar size and checked against everything placed so far
    with a k-d tree (scipy), then greedily among themselves; rejected bodies are drawn again. With ``periodic`` z
    wraps over [0, length), otherwise bodies stay within [r, length - r].
    The bodies start low in the drum, below a level y_cap that leaves room for them at a solids
    fraction ``loose_packing`` (raised by R/20 whenever fewer than 2 % of a round's candidates fit), so
    that they settle from a small height: in a 10 m mill a ball dropped from the top would land at
    14 m/s.
    """
    from scipy.spatial import cKDTree

    require_range("loose_packing", loose_packing, 0.0, 1.0, low_open=True)
    diam = np.asarray(diam, float)
    order = np.argsort(-diam)
    placed_pos = np.zeros((0, 3))
    placed_r = np.zeros(0)
    out = np.zeros((diam.size, 3))
    todo = list(order)
    shifts = [0.0, length, -length] if periodic else [0.0]
    solid = float(np.sum(math.pi * diam**3 / 6.0))
    target = min(1.0, solid / (loose_packing * math.pi * r_inner**2 * length))  # share of the disc to fill
    # the chord whose circular segment below holds that share lies at y = -R cos(theta)
    y_cap = r_inner if target >= 1 else -r_inner * math.cos(segment_half_angle(target)) if target > 0 else -r_inner
    for _ in range(max_rounds):
        if not todo:
            return out
        # one size group at a time (within a factor 0.7 of the largest left): small bodies must not
        # take the room that the large ones need first
        sizes_left = diam[np.array(todo[:batch])]
        idx = np.array(todo[:max(1, int(np.count_nonzero(sizes_left >= 0.7 * sizes_left[0])))])
        r = diam[idx] / 2
        xy = _points_in_disc_below(r_inner - r, y_cap - r, rng)
        z = length * rng.random(idx.size) if periodic else r + (length - 2 * r) * rng.random(idx.size)
        cand = np.c_[xy, z]
        ok = np.ones(idx.size, bool)
        if placed_r.size:
            images = np.vstack([placed_pos + [0, 0, s] for s in shifts])
            image_r = np.tile(placed_r, len(shifts))
            tree = cKDTree(images)
            for k, near in enumerate(tree.query_ball_point(cand, r + placed_r.max())):
                if near:
                    d = np.linalg.norm(images[near] - cand[k], axis=1)
                    if np.any(d < r[k] + image_r[near]):
                        ok[k] = False
        # greedy within the batch: of two overlapping candidates the later one goes
        alive = np.flatnonzero(ok)
        sub = cand[alive]
        sub_img = np.vstack([sub + [0, 0, s] for s in shifts])
        tree_b = cKDTree(sub_img)
        dropped = np.zeros(alive.size, bool)
        if alive.size:
            for a_, b_ in sorted(tree_b.query_pairs(2 * r[alive].max())):
                a0, b0 = a_ % alive.size, b_ % alive.size
                if a0 == b0 or dropped[a0] or dropped[b0]:
                    continue
                if np.linalg.norm(sub_img[a_] - sub_img[b_]) < r[alive[a0]] + r[alive[b0]]:
                    dropped[max(a0, b0)] = True
        keep = np.array(alive[~dropped], int)
        if keep.size < 0.02 * idx.size:
            y_cap = min(r_inner, y_cap + 0.05 * r_inner)
        out[idx[keep]] = cand[keep]
        placed_pos = np.vstack([placed_pos, cand[keep]])
        placed_r = np.concatenate([placed_r, r[keep]])
        done = set(idx[keep].tolist())
        todo = [i for i in todo if i not in done]
    raise InputError(f"the charge ({diam.size} bodies) does not fit inside the lifter tips at random: lower the "
                     f"filling or simulate a longer slice")


def place_on_lattice(diam, r_inner, length, rng, periodic=True, spacing=1.04, jitter=0.02):
    """Positions on square lattices filling the disc of radius ``r_inner`` from the bottom up, largest bodies lowest.

    Bodies are taken in size groups (within a factor 0.8 of the largest left); each group fills rows of a
    square lattice of pitch ``spacing`` x its largest diameter in x, y and z, row by row from where the
    group below ended, each row's sites inside the disc at ``r_inner`` less the radius. With ``periodic`` the
    z sites span [0, length) evenly, otherwise [r, length - r]. Each body is moved by up to ``jitter`` of its
    diameter at random in x, y and z (a perfect lattice settles into layers that never mix), which keeps
    gaps > 0 for ``spacing`` > 1 + 2 ``jitter``. A simple cubic lattice holds a solids fraction of
    pi / (6 spacing^3) = 0.47: beds of any filling a mill runs at (J up to 0.5, 0.3 of it solids) fit.
    """
    require_range("spacing", spacing, 1.0, 2.0, low_open=True)
    require_range("jitter", jitter, 0.0, 0.5 * (spacing - 1.0), high_open=True)
    diam = np.asarray(diam, float)
    order = np.argsort(-diam, kind="stable")
    out = np.zeros((diam.size, 3))
    y_floor = -r_inner  # the lowest centre height the next group may use is above this
    i = 0
    while i < order.size:
        d_group = diam[order[i]]
        group = order[i:][diam[order[i:]] >= 0.8 * d_group]
        a, r = spacing * d_group, d_group / 2
        r_clear = r * (1 + 2 * jitter)  # a centre this far from a wall keeps clear of it, jitter included
        if periodic:
            nz = max(1, int(length // a))
            z_sites = (np.arange(nz) + 0.5) * length / nz
        else:
            if length < 2 * r_clear:
                raise InputError(f"a body of {d_group * 1e3:.4g} mm does not fit a {length * 1e3:.4g} mm long mill")
            nz = int((length - 2 * r_clear) // a) + 1
            z_sites = r_clear + np.arange(nz) * ((length - 2 * r_clear) / max(nz - 1, 1))
        rho = r_inner - r_clear  # the farthest a centre may sit from the axis
        y = y_floor + r_clear
        sites = []
        need = group.size
        while need > 0:
            if y > rho:
                raise InputError(f"the charge ({diam.size} bodies) does not fit inside the lifter tips on a lattice: "
                                 f"lower the filling")
            half = math.sqrt(max(rho * rho - y * y, 0.0))
            x = np.arange(-half, half + 1e-12, a)
            x = x - 0.5 * (x[-1] + x[0]) if x.size else x  # centred in the row
            row = np.array([(xx, y, zz) for zz in z_sites for xx in x]).reshape(-1, 3)
            sites.append(row)
            need -= row.shape[0]
            y += a
        sites = np.vstack(sites)[:group.size]
        out[group] = sites + d_group * jitter * (2 * rng.random((group.size, 3)) - 1)
        if periodic:
            out[group, 2] = np.mod(out[group, 2], length)
        y_floor = sites[:, 1].max() + r_clear
        i += group.size
    return out
