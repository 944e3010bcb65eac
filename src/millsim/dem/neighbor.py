"""Neighbour search: a multi-level cell grid that stays linear in N for wide size distributions.

Particles are put into levels by radius (within a level radii differ by at most a factor 2). Level l
has its own grid with cell size h_l = 2 r_max,l + skin. A pair (i, j) with level(i) <= level(j) is
found from i by scanning the cells of j's level around i: since r_i + r_j + skin <= h_level(j),
nothing is missed, and a small sphere never scans cells sized for a large one (the cost of a single
grid set by the largest sphere). Same-level pairs are met once (a half stencil: the own cell and the
13 cells after it), cross-level pairs once (from the smaller particle), so the list is a half list;
the owner of a pair may be either particle. Periodicity along z is handled with the minimum
image. The list is rebuilt only when some particle has moved more than skin/2 since the last build.
A particle may have a wider skin of its own (s_i > skin: a fast one, Simulation's ``skin_by_speed``); it then lists
all its pairs itself, r_i + r_j + (s_i + s_j)/2 apart, from every level's cells within that reach, and may move
s_i/2.

The list is CSR: pairs of particle i are ``pair_j[pair_start[i]:pair_start[i+1]]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from millsim.dem.detection import nearest_image, wrap_into_period

LEVEL_RATIO = 2.0
PAIR_INDEX = np.int32  # partner indices of the list: half the bytes the pair loop streams each step


def particle_levels(radius):
    """Level of each particle (0 = smallest) and the largest radius in each level."""
    r = np.asarray(radius, float)
    if r.size == 0:
        return np.zeros(0, np.int64), np.zeros(1)
    r_max = r.max()
    if r_max < 1.999999 * r.min():
        # every ratio r_max / r is below 2 by more than the 1e-12 below, so one level: a ball charge's
        # rebuilds take no logarithm of every radius
        return np.zeros(r.size, np.int64), np.array([r_max])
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


@njit(cache=True)
def bounding_box(pos):
    """Per-axis minimum and maximum of an (n, 3) array (numpy's axis-0 reductions are 100x slower here)."""
    lo = pos[0].copy()
    hi = pos[0].copy()
    for i in range(1, pos.shape[0]):
        for a in range(3):
            v = pos[i, a]
            if v < lo[a]:
                lo[a] = v
            elif v > hi[a]:
                hi[a] = v
    return lo, hi


@njit(cache=True, inline="always")
def _wrap(c, n):
    c = c % n
    return c + n if c < 0 else c


@njit(cache=True, parallel=True)
def _bin_level(pos, members, lo, h, dims, periodic_z, zlo):
    """Counting sort of one level's particles into its cells. Returns (cell_start, cell_particles)."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    ncell = nx * ny * nz
    counts = np.zeros(ncell + 1, np.int64)
    cell_of = np.empty(members.size, np.int64)
    for k in prange(members.size):  # the cells in parallel, the counting sort itself in order
        i = members[k]
        cx = min(max(int((pos[i, 0] - lo[0]) / h[0]), 0), nx - 1)
        cy = min(max(int((pos[i, 1] - lo[1]) / h[1]), 0), ny - 1)
        if periodic_z:
            cz = _wrap(int(math.floor((pos[i, 2] - zlo) / h[2])), nz)
        else:
            cz = min(max(int((pos[i, 2] - lo[2]) / h[2]), 0), nz - 1)
        cell_of[k] = (cz * ny + cy) * nx + cx
    for k in range(members.size):
        counts[cell_of[k] + 1] += 1
    for c in range(ncell):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    cell_particles = np.empty(members.size, np.int64)
    for k in range(members.size):
        c = cell_of[k]
        cell_particles[fill[c]] = members[k]
        fill[c] += 1
    return counts, cell_particles


@njit(cache=True, parallel=True, error_model="numpy")
def _search(pos, radius, level, skin, n_levels, los, hs, dims, starts_off, cells_off, cell_start_all,
            cell_particles_all, cell_xyzr, rank, periodic_z, zlo, lz, level_rmax, extra, extra_max, blocks,
            block_bounds, write_lo, write_hi, exact, counts, pair_j):
    """Find the pairs of the particles in ``blocks`` (ranges ``block_bounds``); returns nothing, sets
    ``counts[i]`` (pairs found from i) and writes partners into ``pair_j``.

    Block b writes its particles' partners one after the other from ``write_lo[b]``, never at or
    beyond ``write_hi[b]`` (a block that finds more keeps counting: the caller sees the overflow in
    the counts). With ``exact`` the writes start at ``write_lo[block_bounds[b]..]``, i.e. ``write_lo``
    is the final ``pair_start`` (the fill pass after an exact count).

    Candidates are read from ``cell_xyzr`` (x, y, z, r in cell order, contiguous within a cell).
    Within its own level a particle scans a half stencil: its own cell (partners after it in cell
    order, ``rank``) and the 13 cells after it in (z, y, x) order, so each same-level pair is met
    once; a periodic level with fewer than 3 cells along z, where +1 and -1 are one cell, scans all
    27 cells and keeps j > i instead. Larger levels are scanned in full from the smaller particle.

    ``extra[i]`` > 0 (a wider skin, ``extra_max`` the largest): such a particle lists all its pairs itself, from every
    level's cells within its reach (:func:`_scan_wide`; with another wide one only when it has the lower index), and
    the others skip it.
    """
    any_wide = extra_max > 0.0
    # the candidates' loop tests without branching on the set-up: a nearest image across an infinite length is
    # the separation itself, and a partner's extra skin is read as zero where no particle has one
    lz_image = lz if periodic_z else np.inf
    xyzr = cell_xyzr.ravel()
    cell_extra = np.zeros(cell_particles_all.size)  # each candidate's extra skin, in cell order
    if any_wide:
        for kk in range(cell_particles_all.size):
            cell_extra[kk] = extra[cell_particles_all[kk]]
    for kb in prange(blocks.size):
        b = blocks[kb]
        w = write_lo[block_bounds[b]] if exact else write_lo[b]
        w_end = write_lo[block_bounds[b + 1]] if exact else write_hi[b]
        for i in range(block_bounds[b], block_bounds[b + 1]):
            li = level[i]
            xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
            ri = radius[i]
            if any_wide and extra[i] > 0.0:
                w, counts[i] = _scan_wide(i, xi, yi, zi, ri, skin, n_levels, los, hs, dims, starts_off, cells_off,
                                          cell_start_all, cell_particles_all, xyzr, periodic_z, zlo, lz_image,
                                          level_rmax, extra[i], cell_extra, extra_max, w, w_end, pair_j)
                continue
            ri_skin = ri + skin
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
                same = lj == li
                small_periodic = periodic_z and nz < 3
                half = same and not small_periodic
                # z offsets: in a periodic grid with fewer than 3 cells, -1 and +1 would visit a cell twice
                oz_lo, oz_hi = -1, 1
                if small_periodic:
                    oz_lo, oz_hi = 0, nz - 1
                if half:
                    oz_lo = 0
                base = starts_off[lj]
                off = cells_off[lj]
                any_order = not (same and small_periodic)  # else a same-level pair is met twice: kept from j > i
                for oz in range(oz_lo, oz_hi + 1):
                    if periodic_z:
                        ccz = _wrap(cz + oz, nz)
                    else:
                        ccz = cz + oz
                        if ccz < 0 or ccz >= nz:
                            continue
                    for oy in range(-1, 2):
                        if half and oz == 0 and oy < 0:
                            continue
                        ccy = cy + oy
                        if ccy < 0 or ccy >= ny:
                            continue
                        # cells cx - 1 .. cx + 1 of a row follow each other in (z, y, x) order, and so do
                        # their particles: one range instead of three cells
                        own_row = half and oz == 0 and oy == 0
                        x_lo = cx if own_row else max(cx - 1, 0)
                        x_hi = min(cx + 1, nx - 1)
                        c_row = (ccz * ny + ccy) * nx
                        a = rank[i] + 1 if own_row else cell_start_all[base + c_row + x_lo]  # own cell: after i
                        e = cell_start_all[base + c_row + x_hi + 1]
                        for k in range(a, e):
                            # unsigned: the loads need no wrap-around of negative indices
                            kk = np.uint64(off + k)
                            b4 = np.uint64(4) * kk
                            j = cell_particles_all[kk]
                            dx = xyzr[b4] - xi
                            dy = xyzr[b4 + np.uint64(1)] - yi
                            dz = nearest_image(xyzr[b4 + np.uint64(2)] - zi, lz_image)
                            cut = ri_skin + xyzr[b4 + np.uint64(3)]
                            # which candidates are pairs cannot be predicted: the partner is written at the
                            # cursor whatever the test says and the cursor advances by its outcome (a wide
                            # partner lists the pair itself)
                            hit = (dx * dx + dy * dy + dz * dz < cut * cut) & (cell_extra[kk] <= 0.0) & (
                                any_order | (j > i))
                            if w < w_end:
                                pair_j[w] = j
                            w += hit
                            out += hit
            counts[i] = out


@njit(cache=True, error_model="numpy")
def _scan_wide(i, xi, yi, zi, ri, skin, n_levels, los, hs, dims, starts_off, cells_off, cell_start_all,
               cell_particles_all, xyzr, periodic_z, zlo, lz, level_rmax, ei, cell_extra, extra_max, w, w_end,
               pair_j):
    """The pairs of a particle with a wider skin (its extra ``ei`` > 0), from the cells of every level within its
    reach r_i + r_max,l + skin + extra_i + extra_max; returns (write cursor, pairs found). ``xyzr``: the candidates'
    x, y, z, r in cell order, flat; ``cell_extra``: their extra skins; ``lz``: the periodic length (inf: none). A
    pair with another wide particle is listed from the lower index."""
    out = 0
    for lj in range(n_levels):
        nx, ny, nz = dims[lj, 0], dims[lj, 1], dims[lj, 2]
        reach = ri + level_rmax[lj] + skin + ei + extra_max
        x_lo = max(int(math.floor((xi - reach - los[lj, 0]) / hs[lj, 0])), 0)
        x_hi = min(int(math.floor((xi + reach - los[lj, 0]) / hs[lj, 0])), nx - 1)
        y_lo = max(int(math.floor((yi - reach - los[lj, 1]) / hs[lj, 1])), 0)
        y_hi = min(int(math.floor((yi + reach - los[lj, 1]) / hs[lj, 1])), ny - 1)
        if periodic_z:
            z_lo = int(math.floor((zi - reach - zlo) / hs[lj, 2]))
            z_hi = int(math.floor((zi + reach - zlo) / hs[lj, 2]))
            if z_hi - z_lo + 1 >= nz:  # the reach spans the period: each cell once
                z_lo, z_hi = 0, nz - 1
        else:
            z_lo = max(int(math.floor((zi - reach - los[lj, 2]) / hs[lj, 2])), 0)
            z_hi = min(int(math.floor((zi + reach - los[lj, 2]) / hs[lj, 2])), nz - 1)
        if x_lo > x_hi or y_lo > y_hi:
            continue
        base = starts_off[lj]
        for cz in range(z_lo, z_hi + 1):
            ccz = _wrap(cz, nz) if periodic_z else cz
            for ccy in range(y_lo, y_hi + 1):
                c_row = (ccz * ny + ccy) * nx
                for k in range(cell_start_all[base + c_row + x_lo], cell_start_all[base + c_row + x_hi + 1]):
                    kk = np.uint64(cells_off[lj] + k)  # unsigned, branch-free: as in :func:`_search`
                    b4 = np.uint64(4) * kk
                    j = cell_particles_all[kk]
                    ej = cell_extra[kk]
                    dx = xyzr[b4] - xi
                    dy = xyzr[b4 + np.uint64(1)] - yi
                    dz = nearest_image(xyzr[b4 + np.uint64(2)] - zi, lz)
                    cut = ri + xyzr[b4 + np.uint64(3)] + skin + (ei + ej)
                    hit = (dx * dx + dy * dy + dz * dz < cut * cut) & (j != i) & ((ej <= 0.0) | (j > i))
                    if w < w_end:
                        pair_j[w] = j
                    w += hit
                    out += hit
    return w, out


@njit(cache=True, parallel=True)
def _compact_blocks(blocks, block_bounds, seg_lo, seg, pair_start, pair_j):
    """Copy each listed block's segment of ``seg`` to its place in the final list."""
    for kb in prange(blocks.size):
        b = blocks[kb]
        dst = pair_start[block_bounds[b]]
        src = seg_lo[b]
        for k in range(pair_start[block_bounds[b + 1]] - dst):
            pair_j[dst + k] = seg[src + k]


@njit(cache=True, parallel=True)
def _gather_cells(pos, radius, cell_particles, cell_start, cells_off_l, cell_xyzr, rank):
    """Positions and radii in cell order, and each particle's place within its cell."""
    ncell = cell_start.size - 1
    for c in prange(ncell):
        for k in range(cell_start[c], cell_start[c + 1]):
            i = cell_particles[k]
            kk = cells_off_l + k
            cell_xyzr[kk, 0] = pos[i, 0]
            cell_xyzr[kk, 1] = pos[i, 1]
            cell_xyzr[kk, 2] = pos[i, 2]
            cell_xyzr[kk, 3] = radius[i]
            rank[i] = k


@njit(cache=True, parallel=True)
def particle_speeds(vel):
    """|v_i| of each particle (m/s), summed in the order numpy's einsum sums the squares ((x² + z²) + y²), so that
    the skins are those of the numpy rule to the last bit."""
    n = vel.shape[0]
    speed = np.empty(n)
    for i in prange(n):
        speed[i] = math.sqrt((vel[i, 0] * vel[i, 0] + vel[i, 2] * vel[i, 2]) + vel[i, 1] * vel[i, 1])
    return speed


def skins_by_speed(vel, skin, cap, share):
    """Each particle's skin, ``skin`` clip(|v_i| / v_ref, 1, ``cap``) (m), with v_ref = max(v_max / 2, v_q) and v_q
    the ``share`` quantile of the speeds (numpy's linear quantile, to the last bit). An empty array where all keep
    the one skin: no particle faster than v_ref, or a speed not finite. Simulation.particle_skins gives the rule's
    reasons."""
    speed = particle_speeds(vel)
    n = speed.size
    if n == 0:
        return np.zeros(0)
    v_max = float(speed.max())
    if not math.isfinite(v_max):
        return np.zeros(0)  # the step loop stops on it; the list keeps the one skin meanwhile
    # numpy's "linear" quantile: virtual index (n - 1) q between the sorted speeds below and above it, the two
    # order statistics from numpy's partition (compiled, a partition costs every fresh machine seconds of compile)
    virtual = (n - 1) * share
    below = int(math.floor(virtual))
    above = min(below + 1, n - 1)
    gamma = virtual - below
    part = np.partition(speed, below)
    a = float(part[below])
    b = float(part[below + 1:].min()) if above > below else a  # the next order statistic: the least above
    diff = b - a
    v_q = b - diff * (1.0 - gamma) if gamma >= 0.5 else a + diff * gamma
    v_ref = max(0.5 * v_max, v_q)
    if not v_max > v_ref:
        return np.zeros(0)
    return skin * np.clip(speed / v_ref, 1.0, cap)


SEARCH_BLOCK = 512  # particles per block of the search (each block writes its own stretch of the list)
SEARCH_HEADROOM = 1.25  # one-pass search: room per block for this share above the expected pairs


def build_pairs(pos, radius, skin, periodic_z=False, zlo=0.0, zhi=0.0, expected_pairs=None, particle_skin=None):
    """Half neighbour list of all pairs closer than r_i + r_j + skin. Returns (pair_start, pair_j).

    With ``expected_pairs`` (per particle, e.g. its count in the last list) the search runs once,
    each block of particles writing into room for SEARCH_HEADROOM times its expected pairs, and
    only the blocks that found more are searched again; without it, a counting pass comes first.
    Either way the list is the same. ``particle_skin``: each particle's own skin s_i >= ``skin`` (m); the
    pairs are then those closer than r_i + r_j + (s_i + s_j) / 2 (the grids stay sized for ``skin``).
    """
    n = pos.shape[0]
    if n == 0:
        return np.zeros(1, np.int64), np.zeros(0, PAIR_INDEX)
    if particle_skin is None:
        extra, extra_max = np.zeros(1), 0.0
    else:
        extra = 0.5 * (np.asarray(particle_skin, float) - skin)
        if extra.shape != (n,) or not np.all(extra >= 0.0):
            raise ValueError(f"particle_skin must hold one skin >= skin = {skin!r} m per particle")
        extra_max = float(extra.max())
    level, level_rmax = particle_levels(radius)
    n_levels = level_rmax.size
    lo, hi = bounding_box(pos)
    lz = zhi - zlo
    if periodic_z and (lo[2] < zlo or hi[2] > zhi):
        # the search's nearest-image test holds for separations under 1.5 lz: bodies inside the box
        pos = pos.copy()
        wrap_into_period(pos, 2, zlo, lz)
        lo, hi = bounding_box(pos)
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
    cell_xyzr = np.empty((cell_particles_all.size, 4))
    rank = np.empty(n, np.int64)
    for lv in range(n_levels):
        _gather_cells(pos, radius, cells[lv], starts[lv], cells_off[lv], cell_xyzr, rank)
    grid = (pos, radius, level, skin, n_levels, los, hs, dims, starts_off, cells_off, cell_start_all,
            cell_particles_all, cell_xyzr, rank, periodic_z, zlo, lz, level_rmax, extra, extra_max)
    block_bounds = np.minimum(np.arange(0, n + SEARCH_BLOCK, SEARCH_BLOCK, dtype=np.int64), n)
    n_blocks = block_bounds.size - 1
    all_blocks = np.arange(n_blocks, dtype=np.int64)
    counts = np.zeros(n, np.int64)
    pair_start = np.zeros(n + 1, np.int64)
    if expected_pairs is None:
        redo = all_blocks
        none = np.zeros(n_blocks, np.int64)
        _search(*grid, all_blocks, block_bounds, none, none, False, counts, np.zeros(0, PAIR_INDEX))
        np.cumsum(counts, out=pair_start[1:])
        pair_j = np.empty(pair_start[-1], PAIR_INDEX)
    else:
        cum = np.zeros(n + 1)
        np.cumsum(expected_pairs, out=cum[1:])
        room = (SEARCH_HEADROOM * np.maximum(np.diff(cum[block_bounds]), 0.0) + 16).astype(np.int64)
        seg_lo = np.zeros(n_blocks + 1, np.int64)
        np.cumsum(room, out=seg_lo[1:])
        seg = np.empty(seg_lo[-1], PAIR_INDEX)
        _search(*grid, all_blocks, block_bounds, seg_lo, seg_lo[1:], False, counts, seg)
        np.cumsum(counts, out=pair_start[1:])
        pair_j = np.empty(pair_start[-1], PAIR_INDEX)
        found = pair_start[block_bounds[1:]] - pair_start[block_bounds[:-1]]
        fits = found <= room
        _compact_blocks(all_blocks[fits], block_bounds, seg_lo, seg, pair_start, pair_j)
        redo = all_blocks[~fits]
    if redo.size:
        _search(*grid, redo, block_bounds, pair_start, pair_start, True, counts, pair_j)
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
def map_pairs(old_start, old_j, old_row, new_index, new_start, new_j):
    """Where each contact of the old list lies in the new one (rows sorted by j).

    ``old_row[p]`` is the pool row of old pair p (-1: no contact); ``new_index`` maps old particle
    indices to new ones (-1 if removed). Returns, per new pair, the pool row it takes over (-1:
    none) and whether its owner flipped (the pair is now listed from j), which negates the antisymmetric
    history columns (shear, forces, torques).
    """
    src = np.full(new_j.size, -1, np.int64)
    flip = np.zeros(new_j.size, np.int8)
    n_old = old_start.size - 1
    for io in prange(n_old):
        for p in range(old_start[io], old_start[io + 1]):
            if old_row[p] < 0:
                continue
            a = new_index[io]
            b = new_index[old_j[p]]
            if a < 0 or b < 0:
                continue
            q = _find(new_start, new_j, a, b)
            flipped = 0
            if q < 0:
                q = _find(new_start, new_j, b, a)
                flipped = 1
            if q < 0:
                continue
            src[q] = old_row[p]
            flip[q] = flipped
    return src, flip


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
