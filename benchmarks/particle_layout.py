"""The pair kernel on today's particle arrays against the same kernel reading packed particle rows, on one state.

    python benchmarks/particle_layout.py [--case S] [--rounds 9]

The engine keeps each particle quantity in an array of its own (position, velocity, spin, radius, mass, material),
so a contact reads body j from six places in memory. Here the pair kernel's chunk work is rewritten to read them from
packed rows instead, in two layouts: one row of 16 floats per particle (position, velocity, spin, radius, mass,
material), and a row of 4 (position, radius: what the walk through the neighbour list reads for every listed pair)
beside a row of 8 (velocity, spin, mass, material: what a touching contact reads besides). The case is settled and
spun up as in ``drum_slice.py``; the three kernels then run on the same state in turn (the contact histories put
back before each check), which shows that they give the same forces, torques and histories bit for bit, and are
timed alternately, windows of 50 calls, in one process. Prints ns per particle for each and the ratios of the
medians. Only the kernel changes: nothing here keeps the packed rows up to date through a step.
"""

from __future__ import annotations

import argparse
import inspect
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
from numba import njit, prange

sys.path.insert(0, str(Path(__file__).parent))

import drum_slice  # noqa: E402
from millsim.dem import kernels  # noqa: E402
from millsim.dem.step import ended_list_capacity  # noqa: E402
from millsim.dem.structures import Particles  # noqa: E402

# what the rewritten kernels read instead of the particle arrays; each replacement must match (checked)
ROWS16 = [
    ("def _pair_forces_of_chunk(c, particles,", "def chunk_rows(c, rows, particles,"),
    ("pos, vel, omega = particles.position, particles.velocity, particles.angular_velocity", "pos = rows"),
    ("ri = radius[i]", "ri = rows[i, 9]"),
    ("mi = material[i]", "mi = np.int64(rows[i, 11])"),
    ("rj = radius[j]", "rj = rows[j, 9]"),
    ("mj = material[j]", "mj = np.int64(rows[j, 11])"),
    ("_relative_velocity(vel, omega, i, j,", "_relative_velocity_rows(rows, 3, 6, i, j,"),
    ("mass[i]", "rows[i, 10]"),
    ("mass[j]", "rows[j, 10]"),
]
ROWS4_8 = [
    ("def _pair_forces_of_chunk(c, particles,", "def chunk_rows(c, hot, rows, particles,"),
    ("pos, vel, omega = particles.position, particles.velocity, particles.angular_velocity", "pos = hot"),
    ("ri = radius[i]", "ri = hot[i, 3]"),
    ("mi = material[i]", "mi = np.int64(rows[i, 7])"),
    ("rj = radius[j]", "rj = hot[j, 3]"),
    ("mj = material[j]", "mj = np.int64(rows[j, 7])"),
    ("_relative_velocity(vel, omega, i, j,", "_relative_velocity_rows(rows, 0, 3, i, j,"),
    ("mass[i]", "rows[i, 6]"),
    ("mass[j]", "rows[j, 6]"),
]


@njit(inline="always")
def _relative_velocity_rows(q, v, w, i, j, ri, rj, nx, ny, nz):
    """kernels._relative_velocity with the velocity in columns v..v+2 and the spin in w..w+2 of rows ``q``."""
    wx = ri * q[i, w] + rj * q[j, w]
    wy = ri * q[i, w + 1] + rj * q[j, w + 1]
    wz = ri * q[i, w + 2] + rj * q[j, w + 2]
    vrx = q[i, v] - q[j, v] - (wy * nz - wz * ny)
    vry = q[i, v + 1] - q[j, v + 1] - (wz * nx - wx * nz)
    vrz = q[i, v + 2] - q[j, v + 2] - (wx * ny - wy * nx)
    return vrx, vry, vrz, q[i, w] - q[j, w], q[i, w + 1] - q[j, w + 1], q[i, w + 2] - q[j, w + 2]


def rewritten_chunk_kernel(replacements):
    """``kernels._pair_forces_of_chunk`` compiled again with the particle reads replaced (its own module's names in
    scope)."""
    source = textwrap.dedent(inspect.getsource(kernels._pair_forces_of_chunk.py_func))
    for old, new in replacements:
        if old not in source:
            raise SystemExit(f"_pair_forces_of_chunk no longer contains {old!r}: update this benchmark's replacements")
        source = source.replace(old, new)
    source = source.replace("@njit(cache=True, ", "@njit(")  # not cached: its source is not in a file
    scope = dict(vars(kernels), _relative_velocity_rows=_relative_velocity_rows)
    exec(compile(source, "<pair_forces_rows>", "exec"), scope)
    return scope["chunk_rows"]


def rows16_pair_kernel():
    """``kernels.pair_forces`` reading the particles from one row of 16 per particle."""
    chunk = rewritten_chunk_kernel(ROWS16)

    @njit(parallel=True)
    def pair_forces_rows(rows, particles, pairs, contact, law, box, dt, time, buffers, ended_count, ended_rows,
                         dropped):
        for c in prange(pairs.chunks.size - 1):
            lo, hi = kernels.buffer_window(buffers, c)
            ended_count[c], dropped[c] = chunk(np.int64(c), rows, particles, pairs, contact, law, box, dt, time,
                                               buffers.force[lo:hi], buffers.torque[lo:hi], ended_rows)
    return pair_forces_rows


def rows4_8_pair_kernel():
    """``kernels.pair_forces`` reading the particles from a row of 4 and a row of 8 per particle."""
    chunk = rewritten_chunk_kernel(ROWS4_8)

    @njit(parallel=True)
    def pair_forces_rows(hot, rows, particles, pairs, contact, law, box, dt, time, buffers, ended_count, ended_rows,
                         dropped):
        for c in prange(pairs.chunks.size - 1):
            lo, hi = kernels.buffer_window(buffers, c)
            ended_count[c], dropped[c] = chunk(np.int64(c), hot, rows, particles, pairs, contact, law, box, dt, time,
                                               buffers.force[lo:hi], buffers.torque[lo:hi], ended_rows)
    return pair_forces_rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="S", choices=sorted(drum_slice.CASES))
    ap.add_argument("--rounds", type=int, default=9)
    args = ap.parse_args()
    if args.rounds < 1:
        ap.error(f"--rounds {args.rounds}: give at least 1 round of timed windows")
    sim, omega, _ = drum_slice.build(args.case)
    sim.events.keep = False
    sim.run(0.3)
    sim.set_wall_angular_speed(0, omega)
    sim.run(0.5)
    sim._rebuild()
    st, pairs, model = sim.state, sim._pairs, sim.model
    n = len(st)
    particles = Particles(st.position, st.velocity, st.angular_velocity, st.force, st.torque, st.radius, st.mass,
                          st.inertia, st.material, st.fixed, st.particle_id)
    n_chunks = pairs.chunks.size - 1
    buffers = sim._buffers
    fb, tb = buffers.force, buffers.torque
    ended = np.zeros(n_chunks, np.int64)
    ended_rows = np.zeros((n_chunks, ended_list_capacity(n, n_chunks), 2), np.int64)
    dropped = np.zeros(n_chunks, np.int64)
    rows16 = np.zeros((n, 16))
    rows16[:, 0:3], rows16[:, 3:6], rows16[:, 6:9] = st.position, st.velocity, st.angular_velocity
    rows16[:, 9], rows16[:, 10], rows16[:, 11] = st.radius, st.mass, st.material
    hot = np.concatenate([st.position, st.radius[:, None]], axis=1)
    rows8 = np.concatenate([st.velocity, st.angular_velocity, st.mass[:, None], st.material[:, None]], axis=1)
    k16, k48 = rows16_pair_kernel(), rows4_8_pair_kernel()
    tail = (pairs, model.contact, sim._law, model.box, sim.time_step, sim.time, buffers, ended, ended_rows, dropped)
    kernels_by_name = {
        "particle arrays": lambda: kernels.pair_forces(particles, *tail),
        "rows of 16": lambda: k16(rows16, particles, *tail),
        "rows of 4 and 8": lambda: k48(hot, rows8, particles, *tail),
    }
    saved = [a.copy() for a in (pairs.hist, pairs.touch, pairs.row, pairs.pool_free, pairs.pool_n_free)]
    results = []
    for f in kernels_by_name.values():
        for a, s in zip((pairs.hist, pairs.touch, pairs.row, pairs.pool_free, pairs.pool_n_free), saved):
            a[...] = s
        fb[...] = 0.0
        tb[...] = 0.0
        f()
        results.append((fb.copy(), tb.copy(), pairs.hist.copy()))
    same = all(np.array_equal(a, b) for r in results[1:] for a, b in zip(results[0], r))
    print(f"case {args.case}, {n} particles: the same forces, torques and histories bit for bit: {same}")
    times = {k: [] for k in kernels_by_name}
    for _ in range(args.rounds):
        for k, f in kernels_by_name.items():
            t0 = time.perf_counter()
            for _ in range(50):
                f()
            times[k].append((time.perf_counter() - t0) / 50 / n * 1e9)
    base = np.median(times["particle arrays"])
    for k, v in times.items():
        print(f"{k:16s} median {np.median(v):6.2f}, least {min(v):6.2f} ns per particle; "
              f"{np.median(v) / base:.3f} of the arrays'")


if __name__ == "__main__":
    main()
