"""The contact law's branches against its lanes: Hertz normal force and the capped tangential spring, one contact at
a time with branches (as ``contact_update`` is written) and branch-free over arrays of contacts, timed alone.

    python benchmarks/law_vectorization.py

The branchy loop reads and writes rows (as the history pool holds them) and takes the sliding branch per contact;
the branch-free loop reads and writes one array per column and selects instead, which lets LLVM evaluate several
contacts in the lanes of one vector register (the script counts the vector square roots in the compiled code). Both
give the same forces (checked). Single thread, 8000 random contacts, at a friction where most slide and at one
where few do (the branchy loop's branch then predicts well); ns per contact.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

C_DAMP = 2.0 * math.sqrt(5.0 / 6.0)


@njit(fastmath={"contract"}, error_model="numpy")
def law_with_branches(delta, vdot, vt, s_old, y, g, m, r, gam, mu, dt, f_out, s_new):
    for k in range(delta.size):
        sqrt_rd = math.sqrt(r[k] * delta[k])
        f_n = 4.0 / 3.0 * y * sqrt_rd * delta[k] + C_DAMP * gam * math.sqrt(2.0 * y * sqrt_rd * m[k]) * vdot[k]
        k_t = 8.0 * g * sqrt_rd
        c_t = C_DAMP * gam * math.sqrt(k_t * m[k])
        sx, sy, sz = s_old[k, 0] + vt[k, 0] * dt, s_old[k, 1] + vt[k, 1] * dt, s_old[k, 2] + vt[k, 2] * dt
        fx, fy, fz = -k_t * sx, -k_t * sy, -k_t * sz
        fm = math.sqrt(fx * fx + fy * fy + fz * fz)
        f_max = mu * abs(f_n)
        if fm > f_max:
            ratio = f_max / fm
            fx *= ratio
            fy *= ratio
            fz *= ratio
            sx, sy, sz = -fx / k_t, -fy / k_t, -fz / k_t
        else:
            fx -= c_t * vt[k, 0]
            fy -= c_t * vt[k, 1]
            fz -= c_t * vt[k, 2]
        s_new[k, 0], s_new[k, 1], s_new[k, 2] = sx, sy, sz
        f_out[k, 0], f_out[k, 1], f_out[k, 2], f_out[k, 3] = f_n, fx, fy, fz


@njit(fastmath={"contract"}, error_model="numpy")
def law_in_lanes(delta, vdot, vtx, vty, vtz, sox, soy, soz, y, g, m, r, gam, mu, dt, fn, ftx, fty, ftz, snx, sny,
                 snz):
    for k in range(delta.size):
        sqrt_rd = math.sqrt(r[k] * delta[k])
        f_n = 4.0 / 3.0 * y * sqrt_rd * delta[k] + C_DAMP * gam * math.sqrt(2.0 * y * sqrt_rd * m[k]) * vdot[k]
        k_t = 8.0 * g * sqrt_rd
        c_t = C_DAMP * gam * math.sqrt(k_t * m[k])
        sx, sy, sz = sox[k] + vtx[k] * dt, soy[k] + vty[k] * dt, soz[k] + vtz[k] * dt
        fx, fy, fz = -k_t * sx, -k_t * sy, -k_t * sz
        fm = math.sqrt(fx * fx + fy * fy + fz * fz)
        f_max = mu * abs(f_n)
        slide = fm > f_max
        ratio = f_max / fm if slide else 1.0
        gx = fx * ratio if slide else fx - c_t * vtx[k]
        gy = fy * ratio if slide else fy - c_t * vty[k]
        gz = fz * ratio if slide else fz - c_t * vtz[k]
        snx[k] = -gx / k_t if slide else sx
        sny[k] = -gy / k_t if slide else sy
        snz[k] = -gz / k_t if slide else sz
        fn[k], ftx[k], fty[k], ftz[k] = f_n, gx, gy, gz


def _ns_per_contact(f, n, reps=2000):
    f()
    t0 = time.perf_counter()
    for _ in range(reps):
        f()
    return (time.perf_counter() - t0) / reps / n * 1e9


def main(n=8000):
    for mu in (0.5, 50.0):
        _compare(n, mu)


def _compare(n, mu):
    rng = np.random.default_rng(1)
    delta, vdot = rng.uniform(1e-6, 1e-4, n), rng.normal(0.0, 0.1, n)
    vt, s_old = rng.normal(0.0, 0.1, (n, 3)), rng.normal(0.0, 1e-5, (n, 3))
    m, r = rng.uniform(0.01, 0.02, n), rng.uniform(0.003, 0.008, n)
    y, g, gam, dt = 1e8, 4e7, 0.2, 7e-5
    f_rows, s_rows = np.zeros((n, 4)), np.zeros((n, 3))
    columns = [np.ascontiguousarray(a[:, c]) for a in (vt, s_old) for c in range(3)]
    out = [np.zeros(n) for _ in range(7)]
    rows = lambda: law_with_branches(delta, vdot, vt, s_old, y, g, m, r, gam, mu, dt, f_rows, s_rows)
    lanes = lambda: law_in_lanes(delta, vdot, *columns, y, g, m, r, gam, mu, dt, *out)
    rows()
    lanes()
    same = all(np.array_equal(f_rows[:, c], out[c]) for c in range(4)) and \
        all(np.array_equal(s_rows[:, c], out[4 + c]) for c in range(3))
    spring = 8.0 * g * np.sqrt(r * delta) * np.linalg.norm(s_old + vt * dt, axis=1)
    sliding = float(np.mean(spring > mu * np.abs(out[0])))
    asm = law_in_lanes.inspect_asm(law_in_lanes.signatures[0])
    print(f"friction {mu}: same forces and springs bit for bit: {same}; sliding: {sliding:.0%}; vector square roots "
          f"in the branch-free code: {sum('vsqrtpd' in line for line in asm.splitlines())}")
    for _ in range(3):
        print(f"with branches, rows: {_ns_per_contact(rows, n):.2f} ns per contact; branch-free, columns: "
              f"{_ns_per_contact(lanes, n):.2f}")


if __name__ == "__main__":
    main()
