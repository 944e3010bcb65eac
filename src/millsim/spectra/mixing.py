"""Mixing and segregation of the charge in the mill section (Rodriguez, Carvalho & Tavares 2018).

- :func:`section_rsd`: relative standard deviation of particle counts over a grid of the section
  (Rodriguez et al. 2018 eq. 1);
- :func:`radial_distribution`: where each size class sits between the axis and the shell;
- :func:`unsuccessful_collisions`: ball-ball collisions with no rock caught between the balls.
"""

from __future__ import annotations

import numpy as np

from millsim._validation import InputError


def section_rsd(x, y, radius, n_cells=20):
    """RSD of particle counts over the occupied cells of an n x n grid across the mill section (-).

    RSD = sigma / mean of the counts of the cells that hold particles (Rodriguez et al. 2018 eq. 1, whose text as
    extracted writes it as (1/n) sum sigma/x_i: averaged over snapshots, that is this value's mean).
    x, y: positions in the section plane relative to the axis (m); radius: the mill's inside radius
    (m). The lower the RSD, the more uniformly the particles fill the charge. nan for < 2 cells.
    """
    if int(n_cells) != n_cells or n_cells < 2:
        raise InputError(f"n_cells = {n_cells!r} is invalid: it must be a whole number >= 2")
    if not radius > 0:
        raise InputError(f"radius = {radius!r} is invalid: it must be > 0 (m)")
    n_cells = int(n_cells)
    edges = np.linspace(-radius, radius, n_cells + 1)
    counts, _, _ = np.histogram2d(np.asarray(x, float), np.asarray(y, float), bins=(edges, edges))
    occupied = counts[counts > 0]
    if occupied.size < 2:
        return float("nan")
    return float(occupied.std() / occupied.mean())


def radial_distribution(x, y, radius, classes, n_classes, n_bins=20):
    """Fraction of each class's particles in each radial band r/R (rows: classes, columns: bands).

    Perfect radial mixing gives every class the same distribution. Returns (fractions, band edges r/R).
    """
    if int(n_bins) != n_bins or n_bins < 1:
        raise InputError(f"n_bins = {n_bins!r} is invalid: it must be a whole number >= 1")
    if not radius > 0:
        raise InputError(f"radius = {radius!r} is invalid: it must be > 0 (m)")
    r = np.hypot(np.asarray(x, float), np.asarray(y, float)) / radius
    edges = np.linspace(0.0, 1.0, int(n_bins) + 1)
    band = np.clip(np.searchsorted(edges, r, side="right") - 1, 0, int(n_bins) - 1)
    counts = np.zeros((int(n_classes), int(n_bins)))
    np.add.at(counts, (np.asarray(classes, np.int64), band), 1.0)
    total = counts.sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore"):
        return counts / np.where(total > 0, total, np.nan), edges


def unsuccessful_collisions(ball_i, ball_j, rock_pos, rock_radius, gap_fraction=0.5, box_z=None):
    """Which ball-ball collisions caught no rock: no rock within ``gap_fraction`` of its radius of both balls.

    ball_i, ball_j: (n, 4) centre and radius of the two balls of each collision (m); rock_pos (m, 3),
    rock_radius (m,). A rock k is caught when |p_k - p_i| <= R_i + r_k (1 + gap_fraction) and the same
    for j. ``box_z`` = (z_lo, z_hi) makes z periodic. Returns a bool array (True: unsuccessful).
    Seed 003 counts these collisions as the ones that break nothing; its exact capture criterion is
    not in the extracted text, so the gap is a stated, adjustable choice.
    """
    from scipy.spatial import cKDTree

    if not (gap_fraction >= 0 and np.isfinite(gap_fraction)):
        raise InputError(f"gap_fraction = {gap_fraction!r} is invalid: it must be >= 0 and finite (of a rock radius)")
    bi = np.asarray(ball_i, float).reshape(-1, 4)
    bj = np.asarray(ball_j, float).reshape(-1, 4)
    out = np.ones(bi.shape[0], bool)
    rp = np.asarray(rock_pos, float).reshape(-1, 3)
    rr = np.asarray(rock_radius, float).ravel()
    if rp.shape[0] == 0 or bi.shape[0] == 0:
        return out
    if box_z is not None:
        zlo, zhi = box_z
        lz = zhi - zlo

        def wrap(p):
            q = p.copy()
            q[:, 2] = np.mod(q[:, 2] - zlo, lz)
            return q

        span = np.ptp(np.vstack([rp[:, :2], bi[:, :2], bj[:, :2]]), axis=0).max() * 4 + 1.0
        shift = np.array([span / 2, span / 2, 0.0])
        tree = cKDTree(wrap(rp) + shift, boxsize=[2 * span, 2 * span, lz])
        qi, qj = wrap(bi[:, :3]) + shift, wrap(bj[:, :3]) + shift
    else:
        tree = cKDTree(rp)
        qi, qj = bi[:, :3], bj[:, :3]
    reach = 1.0 + gap_fraction
    near = tree.query_ball_point(qi, bi[:, 3] + rr.max() * reach)
    for n, cand in enumerate(near):
        if not cand:
            continue
        cand = np.asarray(cand)
        d_i = _dist(tree.data[cand], qi[n], box_z)
        d_j = _dist(tree.data[cand], qj[n], box_z)
        caught = (d_i <= bi[n, 3] + rr[cand] * reach) & (d_j <= bj[n, 3] + rr[cand] * reach)
        out[n] = not np.any(caught)
    return out


def _dist(points, q, box_z):
    d = points - q
    if box_z is not None:
        lz = box_z[1] - box_z[0]
        d[:, 2] -= lz * np.round(d[:, 2] / lz)
    return np.sqrt((d**2).sum(axis=1))
