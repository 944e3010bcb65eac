"""Contact-history pools: history rows only for contacts that touch, one segment per chunk.

A neighbour pair (or a wall slot) holds no history of its own, only the index of a pool row
(-1 while it does not touch), so that the memory of the neighbour list is a few bytes per pair
and the history (N_HIST floats) is paid only by the contacts that exist. The pool is split into one
segment per chunk of the parallel force loop; a chunk takes rows from its own segment's free
stack, so no two threads ever take the same row. The segments are laid out anew, compacted and
with fresh headroom, at every neighbour rebuild (:func:`relayout`); a segment running low asks for
an early rebuild. Each segment's last row is a spare, never on its stack: the pair kernel computes from it,
for that step and as at a first touch, a contact that starts when its segment is exhausted (more contacts
starting in one step than it had free rows), so that its force does not start late. The wall pools carry one
too and do not use it: their rebuild gives a row to every near particle without a wall contact.

Arrays of a pool: ``rows`` (capacity x width floats), ``touch`` (int8 contact state per row),
``free`` (int32 stack of free rows: segment c's stack occupies ``free[lo[c]:lo[c+1]]``, its top
``n_free[c]``), ``lo`` (segment bounds, n_chunks + 1).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from millsim.dem.detection import sphere_sphere

POOL_HEADROOM = 0.25  # free rows per segment after a rebuild, as a share of its rows in use, and at least
PAIR_POOL_MIN_FREE = 256  # ... this many for pairs (few segments: one per thread)
WALL_POOL_MIN_FREE = 64  # ... and this many for walls (8 segments per thread)
# a segment with fewer free rows than a quarter of its minimum asks for a rebuild at the end of the step
IMMINENT_STEPS = 2  # a rebuild's pairs that may touch within this many steps get rows beyond the headroom, ...
IMMINENT_GAP_SKINS = 1e-3  # ... and those closer than this share of the skin (touching but for round-off)


@njit(cache=True, inline="always")
def pool_take(free, lo, n_free, c):
    """Pop a free row of segment ``c``; -1 when the segment is exhausted."""
    k = n_free[c]
    if k == 0:
        return -1
    k -= 1
    n_free[c] = k
    return free[lo[c] + k]


@njit(cache=True, inline="always")
def pool_give(free, lo, n_free, c, row):
    """Push ``row`` back onto the free stack of segment ``c`` (the segment that gave it out)."""
    free[lo[c] + n_free[c]] = row
    n_free[c] += 1


@njit(cache=True)
def segment_headroom(used, min_free):
    """Free rows a segment gets beyond its ``used`` rows at a rebuild: a POOL_HEADROOM share, at least ``min_free``."""
    return max(min_free, int(POOL_HEADROOM * used))


@njit(cache=True)
def pool_low(n_free, min_free):
    """True when some segment has fewer than ``min_free / 4`` free rows left."""
    for c in range(n_free.size):
        if 4 * n_free[c] < min_free:
            return True
    return False


@njit(cache=True, parallel=True)
def relayout(src_row, flip, q_bounds, old_rows, old_touch, antisymmetric_cols, imminent, min_free):
    """Lay a pool out anew for owners q (pairs or wall slots) split into chunks by ``q_bounds``.

    ``src_row[q]`` is the old row of owner q (-1: none); ``flip[q]`` negates the antisymmetric
    columns (a pair whose owner swapped i and j). Segment c gets, beyond its rows in use, the larger of
    its headroom (:func:`segment_headroom`) and ``imminent[c]`` + ``min_free``, and a spare row at its end (the
    module's docstring), ``imminent[c]`` being the
    contacts that may start at once (a bed placed touching starts all of them in one step; in a moving
    charge about as many end as start, and the headroom, which serves the contacts starting over the
    list's life, covers them: the larger of the two, not their sum).
    Returns (row_of_q, rows, touch, free, lo, n_free).
    """
    n_chunks = q_bounds.size - 1
    used = np.zeros(n_chunks, np.int64)
    for c in prange(n_chunks):
        k = 0
        for q in range(q_bounds[c], q_bounds[c + 1]):
            if src_row[q] >= 0:
                k += 1
        used[c] = k
    lo = np.zeros(n_chunks + 1, np.int64)
    for c in range(n_chunks):
        lo[c + 1] = lo[c] + used[c] + max(segment_headroom(used[c], min_free), imminent[c] + min_free) + 1
    width = old_rows.shape[1]
    rows = np.zeros((lo[n_chunks], width))
    touch = np.zeros(lo[n_chunks], np.int8)
    free = np.empty(lo[n_chunks], np.int32)
    n_free = np.zeros(n_chunks, np.int64)
    row_of_q = np.full(src_row.size, -1, np.int32)
    for c in prange(n_chunks):
        r = lo[c]
        for q in range(q_bounds[c], q_bounds[c + 1]):
            s = src_row[q]
            if s < 0:
                continue
            for col in range(width):
                rows[r, col] = old_rows[s, col]
            if flip[q]:
                for col in antisymmetric_cols:
                    rows[r, col] = -rows[r, col]
            touch[r] = old_touch[s]
            row_of_q[q] = r
            r += 1
        # the stack's top is the lowest free row, so rows are handed out in order; the last row is the spare
        nf = 0
        for rr in range(lo[c + 1] - 2, r - 1, -1):
            free[lo[c] + nf] = rr
            nf += 1
        n_free[c] = nf
    return row_of_q, rows, touch, free, lo, n_free


def empty_pool(width, n_chunks=1, min_free=PAIR_POOL_MIN_FREE):
    """A pool with no rows in use and the minimum headroom in each of ``n_chunks`` segments."""
    src = np.full(0, -1, np.int64)
    return relayout(src, np.zeros(0, np.int8), np.zeros(n_chunks + 1, np.int64), np.zeros((0, width)),
                    np.zeros(0, np.int8), np.zeros(0, np.int64), np.zeros(n_chunks, np.int64), min_free)


@njit(cache=True, parallel=True)
def imminent_pair_contacts(pos, vel, radius, pair_start, pair_j, src_row, chunk_bounds, gap, horizon, periodic_z, lz):
    """Per chunk, the listed pairs without history that may touch within ``horizon`` (s): those whose surface gap
    is below ``gap`` + |v_i - v_j| ``horizon`` (m). The relative speed bounds the closing speed, and ``gap`` takes
    the pairs that touch but for round-off; the pairs of a charge at rest, however close, do not count."""
    n_chunks = chunk_bounds.size - 1
    out = np.zeros(n_chunks, np.int64)
    for c in prange(n_chunks):
        k = 0
        for i in range(chunk_bounds[c], chunk_bounds[c + 1]):
            for p in range(pair_start[i], pair_start[i + 1]):
                # every listed pair is tested and counted by the outcome: which of them hold a contact is
                # unpredictable, a branch on it costs more than the test
                j = pair_j[p]
                rsq = sphere_sphere(pos, i, j, periodic_z, lz)[3]
                du = vel[i, 0] - vel[j, 0]
                dv = vel[i, 1] - vel[j, 1]
                dw = vel[i, 2] - vel[j, 2]
                cut = radius[i] + radius[j] + gap + np.sqrt(du * du + dv * dv + dw * dw) * horizon
                k += (rsq < cut * cut) & (src_row[p] < 0)
        out[c] = k
    return out


@njit(cache=True)
def imminent_wall_contacts(src_row, chunk_bounds, slots):
    """Per chunk of near-wall particles (``chunk_bounds``, ``slots`` slots each, ``src_row`` the old row of each
    slot, -1: none), the near particles without a wall contact: a bed landing on a floor starts a contact for
    each of those in one step."""
    n_chunks = chunk_bounds.size - 1
    out = np.zeros(n_chunks, np.int64)
    for c in range(n_chunks):
        for i in range(chunk_bounds[c], chunk_bounds[c + 1]):
            free = True
            for q in range(i * slots, (i + 1) * slots):
                if src_row[q] >= 0:
                    free = False
                    break
            if free:
                out[c] += 1
    return out
