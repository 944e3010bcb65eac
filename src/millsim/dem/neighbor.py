"""Neighbour search: a multi-level cell grid that stays linear in N for wide size distributions.

Particles are put into levels by radius (within a level radii differ by at most a factor 2). Level l
has its own grid with cell size h_l = 2 r_max,l + skin. A pair (i, j) with level(i) <= level(j) is
found from i by scanning the 27 cells of j's level around i: since r_i + r_j + skin <= h_level(j),
nothing is missed, and a small rock never scans cells sized for a large ball (the cost of a single
grid set by the largest ball). Same-level pairs are kept once (i < j), cross-level pairs once (from
the smaller particle), so the list is a half list. Periodicity along z is handled with the minimum
image. The list is rebuilt only when some particle has moved more than skin/2 since the last build.

The list is CSR: pairs of particle i are ``pair_j[pair_start[i]:pair_start[i+1]]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

LEVEL_RATIO = 2.0
_last_capacity = 32  # width of the search scratch rows, adapted to the last build


def particle_levels(radius):
    """Level of each particle (0 = smallest) and the largest radius in each level."""
    r = np.asarray(radius, float)
    if r.size == 0:
        return np.zeros(0, np.int64), np.zeros(1)
    r_max = r.max()
    # level counted from the largest size down, then flipped so that level 0 holds the smallest
    from_top = np.floor(np.log(r_max / r) / math.log(LEVEL_RATIO) + 1e-12).astype(np.int64)
    n_levels = int(from_top.max()) + 1
    level = (n_levels - 1) - from_top
    level_rmax = np.zeros(n_levels)
    np.maximum.at(level_rmax, level, r)
    # an empty level (a gap in sizes) gets the size of the next smaller one, which is harmless
    for k in range(1, n_levels):
        if level_rmax[k] == 0.0:
            level_rmax[k] = level_rmax[k - 1]
    return level, level_rmax


@njit(cache=True, inline="always")
def _wrap(c, n):
    c = c % n
    return c + n if c < 0 else c


@njit(cache=True)
def _bin_level(pos, members, lo, h, dims, periodic_z, zlo):
    """Counting sort of one level's particles into its cells. Returns (cell_start, cell_particles)."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    ncell = nx * ny * nz
    counts = np.zeros(ncell + 1, np.int64)
    cell_of = np.empty(members.size, np.int64)
    for k in range(members.size):
        i = members[k]
        cx = min(max(int((pos[i, 0] - lo[0]) / h[0]), 0), nx - 1)
        cy = min(max(int((pos[i, 1] - lo[1]) / h[1]), 0), ny - 1)
        if periodic_z:
            cz = _wrap(int(math.floor((pos[i, 2] - zlo) / h[2])), nz)
        else:
            cz = min(max(int((pos[i, 2] - lo[2]) / h[2]), 0), nz - 1)
        c = (cz * ny + cy) * nx + cx
        cell_of[k] = c
        counts[c + 1] += 1
    for c in range(ncell):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    cell_particles = np.empty(members.size, np.int64)
    for k in range(members.size):
        c = cell_of[k]
        cell_particles[fill[c]] = members[k]
        fill[c] += 1
    return counts, cell_particles


@njit(cache=True, parallel=True)
def _search(pos, radius, level, skin, n_levels, los, hs, dims, starts_off, cells_off, cell_start_all,
            cell_particles_all, periodic_z, zlo, lz, cap, scratch):
    """Pairs of each particle i into row i of ``scratch`` (width ``cap``); returns the counts (which
    may exceed ``cap``: the caller then searches again with a wider scratch)."""
    n = pos.shape[0]
    counts = np.zeros(n, np.int64)
    for i in prange(n):
        li = level[i]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        ri = radius[i]
        out = 0
        for lj in range(li, n_levels):
            nx, ny, nz = dims[lj, 0], dims[lj, 1], dims[lj, 2]
            hx, hy, hz = hs[lj, 0], hs[lj, 1], hs[lj, 2]
            cx = min(max(int((xi - los[lj, 0]) / hx), 0), nx - 1)
            cy = min(max(int((yi - los[lj, 1]) / hy), 0), ny - 1)
            if periodic_z:
                cz = _wrap(int(math.floor((zi - zlo) / hz)), nz)
            else:
                cz = min(max(int((zi - los[lj, 2]) / hz), 0), nz - 1)
            # z offsets: in a periodic grid with fewer than 3 cells, -1 and +1 would visit a cell twice
            oz_lo, oz_hi = -1, 1
            if periodic_z and nz < 3:
                oz_lo, oz_hi = 0, nz - 1
            for oz in range(oz_lo, oz_hi + 1):
                if periodic_z:
                    ccz = _wrap(cz + oz, nz)
                else:
                    ccz = cz + oz
                    if ccz < 0 or ccz >= nz:
                        continue
                for oy in range(-1, 2):
                    ccy = cy + oy
                    if ccy < 0 or ccy >= ny:
                        continue
                    for ox in range(-1, 2):
                        ccx = cx + ox
                        if ccx < 0 or ccx >= nx:
                            continue
                        c = (ccz * ny + ccy) * nx + ccx
                        base = starts_off[lj]
                        a = cell_start_all[base + c]
                        b = cell_start_all[base + c + 1]
                        for k in range(a, b):
                            j = cell_particles_all[cells_off[lj] + k]
                            if lj == li and j <= i:
                                continue
                            dx = pos[j, 0] - xi
                            dy = pos[j, 1] - yi
                            dz = pos[j, 2] - zi
                            if periodic_z:
                                dz -= lz * math.floor(dz / lz + 0.5)
                            cut = ri + radius[j] + skin
                            if dx * dx + dy * dy + dz * dz < cut * cut:
                                if out < cap:
                                    scratch[i, out] = j
                                out += 1
        counts[i] = out
    return counts


@njit(cache=True, parallel=True)
def _compact(scratch, counts, pair_start, pair_j):
    for i in prange(counts.size):
        a = pair_start[i]
        for k in range(counts[i]):
            pair_j[a + k] = scratch[i, k]


def build_pairs(pos, radius, skin, periodic_z=False, zlo=0.0, zhi=0.0):
    """Half neighbour list of all pairs closer than r_i + r_j + skin. Returns (pair_start, pair_j)."""
    n = pos.shape[0]
    if n == 0:
        return np.zeros(1, np.int64), np.zeros(0, np.int64)
    level, level_rmax = particle_levels(radius)
    n_levels = level_rmax.size
    lo = pos.min(axis=0)
    hi = pos.max(axis=0)
    lz = zhi - zlo
    los = np.zeros((n_levels, 3))
    hs = np.zeros((n_levels, 3))
    dims = np.zeros((n_levels, 3), np.int64)
    starts, cells = [], []
    starts_off = np.zeros(n_levels + 1, np.int64)
    cells_off = np.zeros(n_levels + 1, np.int64)
    for lv in range(n_levels):
        h = 2.0 * level_rmax[lv] + skin
        members = np.flatnonzero(level == lv)
        los[lv] = lo
        for ax in range(3):
            extent = hi[ax] - lo[ax]
            if ax == 2 and periodic_z:
                nc = max(1, int(lz // h))
                hs[lv, ax] = lz / nc
            else:
                nc = max(1, int(extent // h) + 1)
                hs[lv, ax] = max(h, extent / nc if nc > 0 else h)
            dims[lv, ax] = nc
        cs, cp = _bin_level(pos, members, los[lv], hs[lv], dims[lv], periodic_z, zlo)
        starts.append(cs)
        cells.append(cp)
        starts_off[lv + 1] = starts_off[lv] + cs.size
        cells_off[lv + 1] = cells_off[lv] + cp.size
    cell_start_all = np.concatenate(starts)
    cell_particles_all = np.concatenate(cells) if cells else np.zeros(0, np.int64)
    global _last_capacity
    cap = _last_capacity
    while True:
        scratch = np.empty((n, cap), np.int64)
        counts = _search(pos, radius, level, skin, n_levels, los, hs, dims, starts_off, cells_off, cell_start_all,
                         cell_particles_all, periodic_z, zlo, lz, cap, scratch)
        needed = int(counts.max())
        if needed <= cap:
            break
        cap = needed + 8
    _last_capacity = max(16, needed + 8)
    pair_start = np.zeros(n + 1, np.int64)
    np.cumsum(counts, out=pair_start[1:])
    pair_j = np.empty(pair_start[-1], np.int64)
    _compact(scratch, counts, pair_start, pair_j)
    _sort_rows(pair_start, pair_j)
    return pair_start, pair_j


@njit(cache=True, parallel=True)
def _sort_rows(pair_start, pair_j):
    # rows are short (a few to a few tens of entries): insertion sort in place, no allocation
    for i in prange(pair_start.size - 1):
        a, b = pair_start[i], pair_start[i + 1]
        for k in range(a + 1, b):
            v = pair_j[k]
            m = k - 1
            while m >= a and pair_j[m] > v:
                pair_j[m + 1] = pair_j[m]
                m -= 1
            pair_j[m + 1] = v


@njit(cache=True, parallel=True)
def transfer_history(old_start, old_j, old_hist, old_touch, new_index, new_start, new_j, new_hist, new_touch,
                     antisymmetric_cols):
    """Carry contact history from the old list to the new one (rows sorted by j).

    ``new_index`` maps old particle indices to new ones (-1 if removed). A pair whose owner flips
    (j < i after reordering) has its antisymmetric columns (shear, forces, torques) negated.
    """
    n_old = old_start.size - 1
    for io in prange(n_old):
        for p in range(old_start[io], old_start[io + 1]):
            if old_touch[p] == 0:
                continue
            a = new_index[io]
            b = new_index[old_j[p]]
            if a < 0 or b < 0:
                continue
            sign = 1.0
            owner, other = a, b
            q = _find(new_start, new_j, owner, other)
            if q < 0:
                owner, other = b, a
                sign = -1.0
                q = _find(new_start, new_j, owner, other)
            if q < 0:
                continue
            for c in range(old_hist.shape[1]):
                new_hist[q, c] = old_hist[p, c]
            if sign < 0.0:
                for c in antisymmetric_cols:
                    new_hist[q, c] = -new_hist[q, c]
            new_touch[q] = old_touch[p]


@njit(cache=True, inline="always")
def _find(start, js, i, j):
    lo = start[i]
    hi = start[i + 1] - 1
    while lo <= hi:
        mid = (lo + hi) // 2
        v = js[mid]
        if v == j:
            return mid
        if v < j:
            lo = mid + 1
        else:
            hi = mid - 1
    return -1
