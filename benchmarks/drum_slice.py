"""Drum-slice benchmark (../shared/bench/README.md): cases S, M and SAG, optionally beside LIGGGHTS.

    python benchmarks/drum_slice.py --case S                 # millsim only
    python benchmarks/drum_slice.py --case S --liggghts      # and LIGGGHTS 3.8 on the same case, same run
    python benchmarks/drum_slice.py --case M --spin 0.5 --measure 0.2 --liggghts-same-schedule
                                                             # LIGGGHTS on the same short schedule, 2 ranks
    python benchmarks/drum_slice.py --case S --scale 4       # 4x the slice length (4x the particles)
    python benchmarks/drum_slice.py --case S --scale 100 --settle 0.05 --spin 0.05 --measure 0.02
                                                             # scaling to 1M particles, short schedule

Schedule: settle 0.3 s at rest, spin up 2.0 s, then a timed window of 1.0 s in which the power is
measured (-T_z omega / L, W per metre of slice); ``--profile T`` adds T s with per-kernel timers (their
cost, about 1 microsecond per kernel call, stays out of the timed window). The last line printed is one
JSON object: speed, power, memory, the rebuilds of the timed window and their causes. With ``--rounds N`` the
window is timed N times from one spun-up state (each from a copy, so each does the same work), and beside
``--liggghts-same-schedule`` LIGGGHTS' window N times from its restart, the two taking turns: on a machine whose
speed swings between minutes, the ratio of the medians compares the codes rather than the moments they ran in
(each round is printed to stderr as it ends):
    python benchmarks/drum_slice.py --case S --spin 0.5 --measure 0.2 --liggghts-same-schedule --rounds 7
Case SAG runs at E = 1e9 Pa (at the 1e8 Pa of S and M its 8 mm rocks sink into the 100 mm balls
beyond their radius); a short schedule suffices for its cost per particle-step:
    python benchmarks/drum_slice.py --case SAG --settle 0.3 --spin 0.2 --measure 0.1
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pickle
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from millsim.bodies import BALL, ROCK
from millsim.dem import ContactModel, Materials, Simulation
from millsim.geometry import lifter_liner_mesh
from millsim.mill import DrumSlice
from millsim.mill.charge import place_randomly

G = 9.81
# contact options for like-with-like runs, set from the command line (see main)
OPTIONS = dict(wall_rolling="relative", tangential_cap="liggghts", z_jitter=False, skin_by_speed=True)
CASES = {
    "S": dict(diameter=0.80, length=0.20, n_lifters=12, lifter=0.040, d=0.015),
    "M": dict(diameter=0.80, length=0.20, n_lifters=12, lifter=0.040, d=0.010),
    "SAG": dict(diameter=1.80, length=0.30, n_lifters=16, lifter=0.060, d=None),
}
RHO_STEEL, RHO_ROCK, YOUNGS, NU = 7800.0, 2700.0, 1.0e8, 0.3


def lattice_charge(case, d, length, seed=12345):
    """The LIGGGHTS deck's start (gen.py): a jittered square lattice filling from the bottom.

    Its rows all sit at the same z; with ``--z-jitter`` every sphere moves along z by
    uniform(-0.03 d, 0.03 d) drawn from numpy's default_rng(777) in file order, so that the same
    positions can be written into a LIGGGHTS data file (VALIDATION.md, case M).
    """
    spec = CASES[case]
    pos = DrumSlice(diameter=spec["diameter"], length=length, n_lifters=spec["n_lifters"],
                    lifter_height=spec["lifter"], lifter_width=spec["lifter"], ball_diameter=d,
                    seed=seed).initial_positions(z_jitter=False)
    if OPTIONS["z_jitter"]:
        rng = np.random.default_rng(777)
        pos[:, 2] = np.mod(pos[:, 2] + rng.uniform(-0.03 * d, 0.03 * d, size=len(pos)), length)
    return pos


def sag_charge(length, seed=12345):
    """Balls of 100 mm (10 % bed filling) and rocks of 8-100 mm (15 %), equal mass per log size."""
    spec = CASES["SAG"]
    radius = spec["diameter"] / 2
    v_drum = math.pi * radius**2 * length
    rng = np.random.default_rng(seed)
    n_balls = int(round(0.10 * 0.6 * v_drum / (math.pi * 0.1**3 / 6)))
    rock_volume = 0.15 * 0.6 * v_drum
    # dN/dd ~ d^-4 between 8 and 100 mm: inverse-transform sampling
    lo, hi = 0.008, 0.100
    sizes = []
    vol = 0.0
    while vol < rock_volume:
        u = rng.random(4096)
        dd = (lo**-3 - u * (lo**-3 - hi**-3)) ** (-1 / 3)
        sizes.append(dd)
        vol += np.sum(math.pi * dd**3 / 6)
    sizes = np.concatenate(sizes)
    cum = np.cumsum(math.pi * sizes**3 / 6)
    sizes = sizes[: np.searchsorted(cum, rock_volume) + 1]
    diam = np.concatenate([np.full(n_balls, 0.1), sizes])
    pos = place_randomly(diam, radius - spec["lifter"], length, rng)
    return pos, diam, n_balls


def build(case, scale=1):
    spec = CASES[case]
    length = spec["length"] * scale
    # case SAG at 1e9 Pa: at the 1e8 Pa of S and M a 100 mm ball landing on an 8 mm rock presses it
    # into itself by more than the rock's radius (Hertz: some 50 J into the rock's contacts)
    youngs = 10 * YOUNGS if case == "SAG" else YOUNGS
    mats = Materials().add("steel", RHO_STEEL, youngs, NU).add("rock", RHO_ROCK, youngs, NU)
    mats.add("liner", RHO_STEEL, youngs, NU)
    mats.set_pair("steel", "steel", 0.6, 0.35, 0.05).set_pair("steel", "liner", 0.6, 0.5, 0.05)
    mats.set_pair("rock", "rock", 0.6, 0.5, 0.05).set_pair("rock", "steel", 0.6, 0.5, 0.05)
    mats.set_pair("rock", "liner", 0.6, 0.5, 0.05)
    if case == "SAG":
        omega = 0.75 * math.sqrt(2 * G / spec["diameter"])
    else:
        omega = 0.75 * math.sqrt(2 * G / (spec["diameter"] - spec["d"]))
    # like-with-like: LIGGGHTS' closed-form Hertz damping, its EPSD2 rolling model, its Coulomb cap on
    # the tangential spring alone and, as its hertz model by default (limitForce off), attractive
    # normal force at the end of a contact
    contact = ContactModel("hertz", rolling="epsd2", damping="liggghts", limit_force=False,
                           wall_rolling=OPTIONS["wall_rolling"], tangential_cap=OPTIONS["tangential_cap"])
    # even at 1e9 Pa the small rocks under a falling ball overlap by up to half their radius: allowed
    # (the run reports the largest overlap at the end)
    sim = Simulation(mats, contact, gravity=(0, -G, 0), periodic_z=(0.0, length), time_step_fraction=0.2,
                     max_overlap_fraction=0.8 if case == "SAG" else 0.4, skin_by_speed=OPTIONS["skin_by_speed"])
    liner = lifter_liner_mesh(spec["diameter"], length, spec["n_lifters"], spec["lifter"], spec["lifter"], "liner",
                              angular_speed=0.0, n_z=4 * scale)
    sim.add_wall(liner)
    if case == "SAG":
        pos, diam, n_balls = sag_charge(length)
        sim.add_particles(pos[:n_balls], diam[:n_balls] / 2, "steel", particle_type=BALL)
        sim.add_particles(pos[n_balls:], diam[n_balls:] / 2, "rock", particle_type=ROCK)
    else:
        sim.add_particles(lattice_charge(case, spec["d"], length), spec["d"] / 2, "steel")
    return sim, omega, length


def peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def prepare_millsim(case, scale=1, settle=0.3, spin=2.0):
    """The case built, settled and spun up: (simulation, liner speed rad/s, slice length m, set-up s)."""
    t_build = time.perf_counter()
    sim, omega, length = build(case, scale)
    sim.events.keep = False  # count and sum the events, keep none: memory is the engine's own
    sim.run(steps=1)  # compile (cached after the first run) and set up
    build_s = time.perf_counter() - t_build
    sim.run(settle)
    sim.set_wall_angular_speed(0, omega)  # spin up the liner
    sim.run(spin)
    return sim, omega, length, build_s


def measure_millsim(sim, case, omega, length, measure=1.0, profile=0.0, setup_s=0.0):
    """The timed window of ``measure`` s on ``sim`` as it stands: speed, power, memory, rebuilds (a dict)."""
    n0, imp0, steps0, rebuilds0 = len(sim.events), sim.wall_angular_impulse[0, 2], sim.step, sim.n_rebuilds
    causes0 = dict(sim.rebuilds_by_cause)
    t0 = time.perf_counter()
    sim.run(measure)
    wall = time.perf_counter() - t0
    steps = sim.step - steps0
    rebuilds = sim.n_rebuilds - rebuilds0
    causes = {k: v - causes0[k] for k, v in sim.rebuilds_by_cause.items()}
    torque = (sim.wall_angular_impulse[0, 2] - imp0) / (steps * sim.time_step)
    n = len(sim.state)
    return dict(code="millsim", case=case, **OPTIONS, n_particles=n, steps=steps, time_step_s=sim.time_step,
                wall_s=wall, particle_steps_per_s=n * steps / wall, peak_rss_mb=peak_rss_mb(),
                bytes_per_particle=sim.memory_bytes() / n, power_w_per_m=-torque * omega / length,
                threads=sim.n_threads, rebuilds_in_window=rebuilds, steps_per_rebuild=steps / max(rebuilds, 1),
                rebuilds_by_cause_in_window=causes, rebuilds_in_run=sim.n_rebuilds, events_in_window=len(sim.events) - n0,
                wall_contacts_dropped=sim.wall_contact_overflow, pair_contacts_dropped=sim.pair_contacts_dropped, event_full_scans=sim.event_full_scans,
                wall_contacts_lost=sim.wall_contacts_lost, skin_m=sim.skin, max_overlap_fraction=sim.max_overlap(),
                setup_s=setup_s, kernel_profile=profile_window(sim, profile) if profile > 0 else None)


def run_millsim(case, scale=1, settle=0.3, spin=2.0, measure=1.0, profile=0.0):
    """Build, settle, spin up and time one window (:func:`prepare_millsim`, :func:`measure_millsim`)."""
    sim, omega, length, setup_s = prepare_millsim(case, scale, settle, spin)
    return measure_millsim(sim, case, omega, length, measure, profile, setup_s)


def profile_window(sim, duration):
    """Run ``duration`` s more with the step loop's per-kernel timers on: ns per particle-step of each part
    (pair forces, wall forces, events, integration, rebuilds) and of the rest (loggers, checks, Python)."""
    sim.profile = True
    sim.run(steps=1)  # the first timed block in a process pays a one-time cost that is no kernel's
    n, steps0 = len(sim.state), sim.step
    before = sim.kernel_profile()
    t0 = time.perf_counter()
    sim.run(duration)
    wall = time.perf_counter() - t0
    sim.profile = False
    per = 1e9 / (n * (sim.step - steps0))
    table = {k: (v - before[k]) * per for k, v in sim.kernel_profile().items()}
    table["other"] = wall * per - sum(table.values())
    table["total"] = wall * per
    return {k: round(v, 2) for k, v in table.items()}


LIGGGHTS_DECK = Path(__file__).resolve().parents[1].parent / "shared" / "bench" / "liggghts"


def liggghts_missing():
    """What running the LIGGGHTS deck needs and this machine lacks (empty when nothing)."""
    missing = [p for p in ("mpirun", "liggghts") if shutil.which(p) is None]
    if not (LIGGGHTS_DECK / "in.drum").exists():
        missing.append(f"the shared deck {LIGGGHTS_DECK}")
    return missing


def run_liggghts(case):
    """Run ../shared/bench/liggghts/run.sh CASE and read its timings and power (analyze.py)."""
    runs = Path(os.environ.get("LIGGGHTS_RUNS", "/tmp/liggghts-drum-slice"))
    subprocess.run(["bash", str(LIGGGHTS_DECK / "run.sh"), case], check=True, stdout=subprocess.DEVNULL,
                   env={**os.environ, "LIGGGHTS_RUNS": str(runs)})
    out = {}
    rows = [line.split("\t") for line in (runs / "timings.tsv").read_text().splitlines()[1:]]
    n = {"S": 10240, "M": 34560}[case]
    for row in rows:
        tag, c, model, stage, npr, grid, rf, steps, wall = row[:9]
        if c == case and model == "hertz" and stage == "meas":
            key = f"liggghts_{npr}rank_{grid}"
            out[key] = dict(steps=int(steps), wall_s=float(wall), particle_steps_per_s=n * int(steps) / float(wall))
    res = runs / "results.md"
    if res.exists():
        out["analysis"] = res.read_text()[-3000:]
    return out


def prepare_liggghts_schedule(case, settle, spin, measure):
    """LIGGGHTS 3.8's settling and spin-up on this run's own schedule (the shared deck's stage ``spin``, 2 ranks split
    along z), its restart written: (the runs folder, the steps of a ``measure`` s window), or a dict with an error.

    A quick side-by-side on a short schedule (run.sh's full one takes about an hour for case M).
    """
    runs = Path(os.environ.get("LIGGGHTS_RUNS", "/tmp/liggghts-drum-slice")) / f"schedule_{case}"
    runs.mkdir(parents=True, exist_ok=True)
    for name in ("in.drum", "gen.py"):
        (runs / name).write_text((LIGGGHTS_DECK / name).read_text())
    subprocess.run([sys.executable, "gen.py", case], cwd=runs, check=True, stdout=subprocess.DEVNULL)
    params = runs / f"params_{case}.in"
    dt = float(re.search(r"variable dt\s+equal (\S+)", params.read_text()).group(1))
    text = params.read_text()
    for name, seconds in (("nsettle", settle), ("nspin", spin)):
        text = re.sub(rf"variable {name}\s+equal \S+", f"variable {name} equal {int(round(seconds / dt))}", text)
    params.write_text(text)
    n_meas = int(round(measure / dt))
    if n_meas < 1:
        return dict(error=f"--measure {measure!r} is shorter than one LIGGGHTS step ({dt:.3g} s): not run")
    error = _liggghts_stage(runs, case, "spin", "schedule_spin", n_meas)
    return dict(error=error) if error else (runs, n_meas)


def liggghts_window(runs, case, n_meas, tag="schedule_meas"):
    """One timed window of LIGGGHTS from the restart of :func:`prepare_liggghts_schedule` (stage ``meas``): its own
    "Loop time", as run.sh's; a dict with an error if it failed."""
    error = _liggghts_stage(runs, case, "meas", tag, n_meas)
    if error:
        return dict(error=error)
    loops = re.findall(r"Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms",
                       (runs / f"log_{tag}.txt").read_text())
    wall, _, steps, atoms = loops[-1]
    return dict(steps=int(steps), wall_s=float(wall), n_particles=int(atoms),
                particle_steps_per_s=int(atoms) * int(steps) / float(wall))


def _liggghts_stage(runs, case, stage, tag, n_meas):
    """Run one stage of the deck on 2 ranks along z; None, or what went wrong."""
    mpi = ["mpirun", "--allow-run-as-root", "--bind-to", "core", "-np", "2", "liggghts", "-in", "in.drum"]
    cmd = mpi + ["-log", f"log_{tag}.txt", "-var", "case", case, "-var", "model", "hertz", "-var", "stage", stage,
                 "-var", "px", "1", "-var", "py", "1", "-var", "pz", "2", "-var", "rf", "epsd2", "-var", "tag", tag,
                 "-var", "nmeasrun", str(n_meas)]
    with open(runs / f"screen_{tag}.txt", "w") as screen:  # "-screen none" crashes LIGGGHTS' STL reader
        done = subprocess.run(cmd, cwd=runs, stdout=screen, stderr=subprocess.STDOUT)
    if done.returncode != 0:  # millsim's result is still printed, with this in its place
        return f"LIGGGHTS stage {stage} exited with {done.returncode}: see {screen.name}"
    return None


def run_liggghts_schedule(case, settle, spin, measure):
    """LIGGGHTS 3.8 on this run's own schedule: the spin-up, then one timed window (2 ranks along z)."""
    prepared = prepare_liggghts_schedule(case, settle, spin, measure)
    if isinstance(prepared, dict):
        return prepared
    window = liggghts_window(prepared[0], case, prepared[1])
    if "error" in window:
        return window
    return {"liggghts_2rank_112": dict(window, schedule_s=dict(settle=settle, spin=spin, measure=measure))}


def run_rounds(case, scale, settle, spin, measure, rounds, profile=0.0, liggghts=False):
    """``rounds`` timed windows of millsim from one spun-up state (each from a copy of it, so each does the same
    work), and with ``liggghts`` as many of LIGGGHTS from its restart, taking turns (millsim first in even rounds):
    the machine's swings then fall on both codes alike. Returns the last millsim window's result with ``rounds``
    (each round's speeds) and ``summary`` (the medians, the ratio of the medians and the median of the rounds'
    ratios)."""
    sim, omega, length, setup_s = prepare_millsim(case, scale, settle, spin)
    state = pickle.dumps(sim, protocol=pickle.HIGHEST_PROTOCOL)
    del sim
    prepared = prepare_liggghts_schedule(case, settle, spin, measure) if liggghts else None
    if isinstance(prepared, dict):
        liggghts, peer_error = False, prepared["error"]
    else:
        peer_error = None
    table, result = [], None
    for k in range(rounds):
        row = dict(round=k, first="millsim" if k % 2 == 0 or not liggghts else "liggghts")
        for code in ("millsim", "liggghts") if row["first"] == "millsim" else ("liggghts", "millsim"):
            if code == "millsim":
                result = measure_millsim(pickle.loads(state), case, omega, length, measure, setup_s=setup_s)
                row["millsim"] = result["particle_steps_per_s"]
                row["millsim_power_w_per_m"] = result["power_w_per_m"]
            elif liggghts:
                window = liggghts_window(prepared[0], case, prepared[1], tag=f"schedule_meas_{k}")
                if "error" in window:
                    liggghts, peer_error = False, window["error"]
                    continue
                row["liggghts"] = window["particle_steps_per_s"]
        if "liggghts" in row:
            row["ratio"] = row["millsim"] / row["liggghts"]
        print(json.dumps(row), file=sys.stderr)
        table.append(row)
    if profile > 0:
        result["kernel_profile"] = profile_window(pickle.loads(state), profile)
    summary = dict(millsim_median=float(np.median([r["millsim"] for r in table])))
    peer = [r["liggghts"] for r in table if "liggghts" in r]
    ratios = [r["ratio"] for r in table if "ratio" in r]
    if peer:
        summary.update(liggghts_median=float(np.median(peer)),
                       ratio_of_medians=summary["millsim_median"] / float(np.median(peer)),
                       median_ratio=float(np.median(ratios)), ratio_range=[min(ratios), max(ratios)])
    if peer_error:
        summary["liggghts_error"] = peer_error
    return dict(result, rounds=table, summary=summary, schedule_s=dict(settle=settle, spin=spin, measure=measure))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES), default="S")
    ap.add_argument("--scale", type=int, default=1, help="multiply the slice length (and particle count)")
    ap.add_argument("--measure", type=float, default=1.0, help="timed window (s of simulated time)")
    ap.add_argument("--spin", type=float, default=2.0, help="spin-up before the timed window (s)")
    ap.add_argument("--settle", type=float, default=0.3, help="settling at rest (s)")
    ap.add_argument("--liggghts", action="store_true", help="also run LIGGGHTS 3.8 on the same case")
    ap.add_argument("--liggghts-same-schedule", action="store_true",
                    help="also run LIGGGHTS 3.8 on this run's --settle/--spin/--measure, 2 ranks along z only")
    ap.add_argument("--rounds", type=int, default=1,
                    help="time this many windows from one spun-up state, taking turns with LIGGGHTS' with "
                         "--liggghts-same-schedule, and print their medians and ratios")
    ap.add_argument("--profile", type=float, default=0.0,
                    help="after the timed window, this many s more with per-kernel timers (ns per particle-step)")
    ap.add_argument("--wall-rolling", choices=["absolute", "relative"], default=OPTIONS["wall_rolling"],
                    help="rolling resistance at the liner on the particle's absolute spin or on its spin relative "
                         "to the liner")
    ap.add_argument("--tangential-cap", choices=["coulomb", "liggghts"], default=OPTIONS["tangential_cap"],
                    help="Coulomb cap on spring plus dashpot (millsim's default) or on the spring alone (LIGGGHTS)")
    ap.add_argument("--z-jitter", action="store_true",
                    help="jitter the starting lattice along z too (the LIGGGHTS deck keeps rows at equal z)")
    ap.add_argument("--one-skin", action="store_true",
                    help="one skin for all particles (Simulation's skin_by_speed=False; by default each particle's "
                         "skin is set by its speed at every list build)")
    args = ap.parse_args(argv)
    for name in ("measure", "spin", "settle", "profile"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value >= (0.0 if name in ("settle", "profile") else 1e-9)):
            ap.error(f"--{name} {value!r} is invalid: it must be {'>= 0' if name in ('settle', 'profile') else '> 0'} s")
    if args.rounds < 1:
        ap.error(f"--rounds {args.rounds} is invalid: it must be >= 1")
    if args.rounds > 1 and args.liggghts:
        ap.error("--rounds takes turns with LIGGGHTS on this run's schedule: use --liggghts-same-schedule, "
                 "not --liggghts")
    if (args.liggghts or args.liggghts_same_schedule) and liggghts_missing():
        # checked before millsim's minutes, not after them
        ap.error(f"LIGGGHTS runs need {', '.join(liggghts_missing())} (apt-get install -y liggghts)")
    OPTIONS.update(wall_rolling=args.wall_rolling, tangential_cap=args.tangential_cap, z_jitter=args.z_jitter,
                   skin_by_speed=not args.one_skin)
    peer_deck = args.case != "SAG" and args.scale == 1
    if args.rounds > 1:
        if args.liggghts_same_schedule and not peer_deck:
            print("LIGGGHTS decks exist for cases S and M at scale 1 only", file=sys.stderr)
        print(json.dumps(run_rounds(args.case, args.scale, args.settle, args.spin, args.measure, args.rounds,
                                    args.profile, args.liggghts_same_schedule and peer_deck)))
        return
    result = run_millsim(args.case, args.scale, settle=args.settle, spin=args.spin, measure=args.measure,
                         profile=args.profile)
    if args.liggghts:
        if args.case == "SAG" or args.scale != 1:
            print("LIGGGHTS decks exist for cases S and M at scale 1 only", file=sys.stderr)
        else:
            result["peer"] = run_liggghts(args.case)
    if args.liggghts_same_schedule:
        if args.case == "SAG" or args.scale != 1:
            print("LIGGGHTS decks exist for cases S and M at scale 1 only", file=sys.stderr)
        else:
            result["peer_same_schedule"] = run_liggghts_schedule(args.case, args.settle, args.spin, args.measure)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
