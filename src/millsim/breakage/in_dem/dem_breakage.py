"""Breakage inside the DEM: rocks that carry a fracture energy, are damaged, break into fragments and wear.

    breakage = DemBreakage(sim, settings, rock_type=ROCK, ball_type=BALL, clearance=...)
    sim.run(10.0)
    breakage.summary(), breakage.to_dataset()

The engine is not changed: the collisions it reports (their loading work, dissipation and tangential
dissipation) are taken up by the rocks as they end (:func:`~millsim.breakage.in_dem.kernel.absorb_collisions`);
every ``interval_s`` of simulated time the broken rocks are replaced by their fragments, the worn rocks shrink,
and the state is recorded. Mass is kept in three accounts, rocks + pending fragments + fines, whose sum stays
the mass of the rocks that entered to round-off.
"""

from __future__ import annotations

import math

import numpy as np

from millsim._validation import InputError
from millsim.breakage.energy_split import compliance
from millsim.breakage.in_dem.fines import FinesAccount
from millsim.breakage.in_dem.fragments import breakage_t10, fragment_velocities, place_fragments
from millsim.breakage.in_dem.kernel import (
    CLASS_ROCK_BALL,
    CLASS_ROCK_ROCK,
    CLASS_ROCK_WALL,
    DAMAGE_INCREMENTAL,
    DAMAGE_TAVARES,
    ENERGY_DISSIPATED,
    ENERGY_LOADING,
    ENERGY_NORMAL,
    N_CLASSES,
    N_OUTCOMES,
    OUT_BELOW_MINIMUM,
    OUT_BROKEN,
    OUT_DAMAGED,
    SPLIT_MASS,
    SPLIT_STIFFNESS,
    absorb_collisions,
)
from millsim.breakage.in_dem.settings import BreakageSettings
from millsim.breakage.progeny import sample_fragments

# the user columns this plug-in keeps on each particle (the engine carries them, ParaView shows them)
ORE = "ore"  # int: 1 + the index of the body's ore in settings.ores; 0 not breakable
FRACTURE_ENERGY = "fracture_energy_j_per_kg"  # now (Tavares); what it can still take above E_0 (incremental)
INITIAL_FRACTURE_ENERGY = "initial_fracture_energy_j_per_kg"  # drawn at insertion
DAMAGE = "damage"
EXCESS_ENERGY = "excess_energy_j_per_kg"  # summed specific energy above the elastic threshold (incremental)
BREAKAGE_ENERGY = "breakage_energy_j_per_kg"  # > 0: broken by it, waiting for replacement
SHEAR_ENERGY = "shear_energy_j"  # tangential dissipation taken since the last abrasion step
ABRADED = "abraded_kg"  # mass this body has lost to abrasion
FLOAT_COLUMNS = (FRACTURE_ENERGY, INITIAL_FRACTURE_ENERGY, DAMAGE, EXCESS_ENERGY, BREAKAGE_ENERGY, SHEAR_ENERGY,
                 ABRADED)

OUTCOMES = ("below_minimum", "damaged", "broken")
CONTACT_CLASSES = ("rock-rock", "rock-ball", "rock-wall")
ENERGY_BIN_EDGES = np.logspace(-1, 5, 49)  # J/kg, for the charge's fracture-energy distribution
_ENERGY_CODES = {"loading": ENERGY_LOADING, "normal": ENERGY_NORMAL, "dissipated": ENERGY_DISSIPATED}
assert (CLASS_ROCK_ROCK, CLASS_ROCK_BALL, CLASS_ROCK_WALL) == (0, 1, 2) and N_CLASSES == len(CONTACT_CLASSES)
assert (OUT_BELOW_MINIMUM, OUT_DAMAGED, OUT_BROKEN) == (0, 1, 2) and N_OUTCOMES == len(OUTCOMES)


class DemBreakage:
    """Breakage inside a :class:`~millsim.dem.Simulation` (attached at construction).

    sim: the simulation, with its charge placed (rocks already there get their fracture energies now; rocks
        added later get theirs at the next replacement step).
    settings: :class:`~millsim.breakage.in_dem.BreakageSettings`.
    rock_type, ball_type: the particle types of rocks (breakable when their material has an ore) and balls.
    clearance: ``clearance(points (n, 3), radius) -> (n,)`` how far (m) a sphere there would reach into the
        walls (<= 0 clear); fragments keep within ``sim.placement_tolerance`` of their radius of it. None: the
        fragments are checked against the other bodies only.
    top_size_m: the largest rock size the recorded size distribution covers (a sqrt(2) series from it down to
        the smallest fragment size); default the largest rock now.
    """

    def __init__(self, sim, settings: BreakageSettings, rock_type=1, ball_type=0, clearance=None, top_size_m=None):
        self.sim = sim
        self.settings = settings
        self.rock_type = int(rock_type)
        self.ball_type = int(ball_type)
        self.clearance = clearance
        self.ore_names = list(settings.ores)
        materials = list(sim.materials.materials)
        for name in self.ore_names:
            if name not in materials:
                raise InputError(f"breakage.ores names material {name!r}, which is not a material of the simulation; "
                                 f"valid: {materials}")
        st = sim.state
        self._material_ore = np.zeros(len(materials), np.int32)  # material index -> 1 + ore index (0: none)
        for k, name in enumerate(self.ore_names):
            self._material_ore[sim.materials.index(name)] = k + 1
        balls = st.particle_type == self.ball_type
        bad = np.flatnonzero(balls & (self._material_ore[st.material] > 0))
        if bad.size:
            raise InputError(f"breakage.ores names material {materials[st.material[bad[0]]]!r}, which the balls are "
                             f"made of: only rocks break (name the rocks' material)")
        rocks = st.particle_type == self.rock_type
        if rocks.any():
            unknown = sorted({materials[m] for m in np.unique(st.material[rocks])} - set(self.ore_names))
            if unknown:
                raise InputError(f"breakage.ores has no ore for the rock material(s) {unknown}: give each an ore "
                                 f"(valid ores: millsim ores)")
            d_min = float(2 * st.radius[rocks].min())
            if settings.min_fragment_size_m > d_min * (1 + 1e-9):
                raise InputError(f"breakage.min_fragment_size = {settings.min_fragment_size_m * 1e3:.4g} mm is "
                                 f"invalid: it must not exceed the smallest rock ({d_min * 1e3:.4g} mm)")
        dens, youngs, poisson = sim.materials.property_arrays()
        self._density = dens
        y, nu = youngs.copy(), poisson.copy()
        for name, (modulus, ratio) in settings.moduli.items():
            y[sim.materials.index(name)], nu[sim.materials.index(name)] = modulus, ratio
        self._compliance = compliance(y, nu)
        self._wall_material = np.array([sim.materials.index(w.material) for w in sim.walls] or [0], np.int64)
        ores = settings.ores.values()
        self._gamma = np.array([o.gamma for o in ores])
        self._threshold = np.array([o.elastic_threshold for o in ores])
        self._abrasion_rate = np.array([o.abrasion_rate for o in ores])
        self.rng = np.random.default_rng(settings.seed)
        if top_size_m is None:
            top_size_m = float(2 * st.radius[rocks].max()) if rocks.any() else 10 * settings.min_fragment_size_m
        n = max(1, int(math.ceil(2 * math.log2(top_size_m / settings.min_fragment_size_m))))
        self.size_edges = top_size_m * 2.0 ** (-np.arange(n + 1) / 2.0)
        self.size_edges[-1] = min(self.size_edges[-1], settings.min_fragment_size_m)
        self.fines = FinesAccount(len(self.ore_names), settings.min_fragment_size_m)
        n_ores = len(self.ore_names)
        self.mass_in = np.zeros(n_ores)  # kg of rocks that entered the charge (now, or when they were added)
        self.pending = []  # fragments that found no place yet: masses, sizes, ore, material, where the parent broke
        self.counts = np.zeros((N_OUTCOMES, N_CLASSES), np.int64)  # collisions taken up, since the start
        self.replacements = 0  # rocks broken and replaced
        self.worn_out = 0  # rocks worn below the smallest fragment size
        self.fragments_inserted = 0
        self.removed_ids = []  # ids of the rocks replaced or worn out, in the order they left
        self.abraded_kg = 0.0
        self.max_fragment_overlap = 0.0  # fraction of the smaller radius
        self.max_kinetic_energy_gain = None  # largest share of a parent's kinetic energy a replacement added
        self._records = []
        self._ids_seen = None
        self._row_of_id = np.zeros(0, np.int64)
        self._initialize_new_rocks()
        for name in self.ore_names:
            sim.expect_bodies(settings.min_fragment_size_m / 2, name)
        sim.events.subscribe(self._absorb)
        sim.attach(self.apply, every=settings.interval_s)
        self._record()

    # ------------------------------------------------------------------ per-rock state
    def _initialize_new_rocks(self):
        """Rocks of a breakable material without a fracture energy (new in the charge) draw one from their ore's
        distribution for their size; their mass enters the balance."""
        st = self.sim.state
        n = len(st)
        for name in FLOAT_COLUMNS:
            if name not in st.columns:
                st.columns[name] = np.zeros(n)
        if ORE not in st.columns:
            st.columns[ORE] = np.zeros(n, np.int32)
        fresh = np.flatnonzero((st.particle_type == self.rock_type) & (st.columns[ORE] == 0)
                               & (self._material_ore[st.material] > 0))
        if fresh.size == 0:
            return
        ore = self._material_ore[st.material[fresh]]
        energy = np.empty(fresh.size)
        for k in np.unique(ore):
            sel = ore == k
            dist = self.settings.ores[self.ore_names[k - 1]].distribution
            energy[sel] = dist.sample(2e3 * st.radius[fresh[sel]], rng=self.rng)
            self.mass_in[k - 1] += float(st.mass[fresh[sel]].sum())
        st.columns[ORE][fresh] = ore
        st.columns[INITIAL_FRACTURE_ENERGY][fresh] = energy
        st.columns[FRACTURE_ENERGY][fresh] = energy
        for name in (DAMAGE, EXCESS_ENERGY, BREAKAGE_ENERGY, SHEAR_ENERGY, ABRADED):
            st.columns[name][fresh] = 0.0

    def adopt_restored_rocks(self):
        """Count into the mass balance the rocks that came with their columns (a charge restored from a snapshot):
        from now on they are the mass that entered."""
        st = self.sim.state
        ore = st.columns.get(ORE)
        if ore is None:
            return
        for k in range(len(self.ore_names)):
            self.mass_in[k] = float(st.mass[ore == k + 1].sum()) + self.pending_mass()[k] + self.fines.mass[k].sum()

    def _rows(self):
        """particle id -> row now (-1: gone); rebuilt only when the engine reordered or changed the particles."""
        st = self.sim.state
        if self._ids_seen is not st.particle_id:
            top = int(st.particle_id.max()) + 1 if len(st) else 0
            self._row_of_id = np.full(top, -1, np.int64)
            self._row_of_id[st.particle_id] = np.arange(len(st))
            self._ids_seen = st.particle_id
        return self._row_of_id

    def _absorb(self, rows):
        st, s = self.sim.state, self.settings
        c = st.columns
        if ORE not in c:  # a charge restored without the columns
            self._initialize_new_rocks()
        absorb_collisions(rows, self._rows(), st.mass, st.material, st.particle_type, c[ORE], self.ball_type,
                          self._compliance, self._wall_material, _ENERGY_CODES[s.energy_measure],
                          SPLIT_STIFFNESS if s.split == "stiffness" else SPLIT_MASS, s.minimum_energy_j,
                          s.absorption_efficiency,
                          DAMAGE_TAVARES if s.damage_model == "tavares" else DAMAGE_INCREMENTAL, self._gamma,
                          self._threshold, c[FRACTURE_ENERGY], c[INITIAL_FRACTURE_ENERGY], c[DAMAGE], c[EXCESS_ENERGY],
                          c[BREAKAGE_ENERGY], c[SHEAR_ENERGY], self.counts)

    # ------------------------------------------------------------------ replacement and abrasion
    def apply(self, sim=None):
        """Wear the rocks by the shear energy they took, replace the broken ones by their fragments, place the
        fragments still pending, and record the charge. Called every ``interval_s`` by the simulation."""
        sim = self.sim
        self._initialize_new_rocks()
        st = sim.state
        c = st.columns
        tol = sim.placement_tolerance
        d_min = self.settings.min_fragment_size_m
        remove = []
        broken = np.flatnonzero((c[ORE] > 0) & (c[BREAKAGE_ENERGY] > 0))
        # abrasion: k_a times the shear energy taken, capped at the body's mass (a broken rock's goes with it)
        c[SHEAR_ENERGY][broken] = 0.0
        worn = np.flatnonzero((c[ORE] > 0) & (c[SHEAR_ENERGY] > 0))
        resize_ids, resize_radii, resize_before = [], [], []
        if worn.size:
            rate = self._abrasion_rate[c[ORE][worn] - 1]
            loss = np.minimum(rate * c[SHEAR_ENERGY][worn], st.mass[worn])
            c[SHEAR_ENERGY][worn] = 0.0
            keep = loss > 0
            worn, loss = worn[keep], loss[keep]
            rho = self._density[st.material[worn]]
            d_new = np.cbrt(6.0 * (st.mass[worn] - loss) / (math.pi * rho))
            out = d_new < d_min
            for row in worn[out]:  # worn below the smallest DEM size: all of it is fines now
                self.fines.add_abrasion(c[ORE][row] - 1, float(st.mass[row]), 2 * float(st.radius[row]))
                self.abraded_kg += float(st.mass[row])
                self.worn_out += 1
                remove.append(int(st.particle_id[row]))
            resize_ids = st.particle_id[worn[~out]].copy()
            resize_radii = d_new[~out] / 2
            resize_before = [(int(c[ORE][r]) - 1, float(st.mass[r]), 2 * float(st.radius[r])) for r in worn[~out]]
        # breakage: the broken rocks' fragments, placed inside them
        new = []  # (material index, ore, positions, radii, velocities, spins)
        if broken.size or self.pending:
            obstacles = self._obstacle_finder(exclude=np.concatenate([broken, np.flatnonzero(
                np.isin(st.particle_id, remove))]).astype(np.int64))
            placed_x, placed_r = [], []
            for row in broken:
                remove.append(int(st.particle_id[row]))
                new += self._replace(row, obstacles, placed_x, placed_r, tol)
                self.replacements += 1
            new += self._place_pending(obstacles, placed_x, placed_r, tol)
        # the engine's charge changes: shrink, remove, add (each keeps the contacts of the others)
        if len(resize_ids):
            sim.resize_particles(resize_ids, resize_radii)
            st = sim.state
            rows = self._rows()[resize_ids]
            for (ore, m_before, d_before), row in zip(resize_before, rows):
                lost = m_before - float(st.mass[row])
                self.fines.add_abrasion(ore, lost, d_before)
                st.columns[ABRADED][row] += lost
                self.abraded_kg += lost
        if remove:
            sim.remove_particles(remove)
            self.removed_ids.extend(remove)
        for mat in sorted({m for m, *_ in new}):
            group = [g for g in new if g[0] == mat]
            ore = np.concatenate([np.full(len(g[3]), g[1], np.int32) for g in group])
            radii = np.concatenate([g[3] for g in group])
            # fragments are pristine: fracture energies drawn anew for their sizes
            energy = self.settings.ores[self.ore_names[ore[0] - 1]].distribution.sample(2e3 * radii, rng=self.rng)
            columns = {ORE: ore, FRACTURE_ENERGY: energy, INITIAL_FRACTURE_ENERGY: energy,
                       **{name: 0.0 for name in (DAMAGE, EXCESS_ENERGY, BREAKAGE_ENERGY, SHEAR_ENERGY, ABRADED)}}
            ids = sim.add_particles(np.vstack([g[2] for g in group]), radii, list(sim.materials.materials)[mat],
                                    particle_type=self.rock_type, velocities=np.vstack([g[4] for g in group]),
                                    angular_velocities=np.vstack([g[5] for g in group]), columns=columns,
                                    overlap_tolerance=tol * (1 + 1e-6) + 1e-12)
            self.fragments_inserted += ids.size
        self._record()

    def _obstacle_finder(self, exclude):
        """A function (centre, reach) -> (offsets from the centre, radii) of the bodies within reach, across the
        periodic seam, leaving out the rows ``exclude`` (the rocks about to be replaced)."""
        from scipy.spatial import cKDTree

        sim = self.sim
        st = sim.state
        keep = np.ones(len(st), bool)
        keep[exclude] = False
        pos, rad = st.position[keep], st.radius[keep]
        period = (sim.periodic_z[1] - sim.periodic_z[0]) if sim.periodic_z is not None else 0.0
        tree = cKDTree(pos) if pos.shape[0] else None
        r_max = float(rad.max()) if rad.size else 0.0

        def find(center, reach):
            if tree is None:
                return np.zeros((0, 3)), np.zeros(0)
            shifts = (0.0, period, -period) if period else (0.0,)
            hits = sorted(set().union(*[tree.query_ball_point(center + [0.0, 0.0, s], reach + r_max)
                                        for s in shifts]))
            off = pos[hits] - center
            if period:
                off[:, 2] -= period * np.round(off[:, 2] / period)
            return off, rad[hits]

        return find

    def _obstacles_with(self, obstacles, center, reach, placed_x, placed_r):
        """Offsets from ``center`` and radii of the bodies near it and of the fragments placed in this step (the
        nearest periodic image of each)."""
        off, rad = obstacles(center, reach)
        if placed_x:
            extra = np.asarray(placed_x, float).reshape(-1, 3) - center
            if self.sim.periodic_z is not None:
                period = self.sim.periodic_z[1] - self.sim.periodic_z[0]
                extra[:, 2] -= period * np.round(extra[:, 2] / period)
            off, rad = np.vstack([off, extra]), np.concatenate([rad, np.asarray(placed_r, float)])
        return off, rad

    def _replace(self, row, obstacles, placed_x, placed_r, tol):
        """The fragments of the broken rock ``row``: drawn, placed inside it, moving with it; the rest pending or
        fines. Returns the groups to add."""
        st = self.sim.state
        c = st.columns
        ore_k = int(c[ORE][row]) - 1
        ore = self.settings.ores[self.ore_names[ore_k]]
        mass, radius = float(st.mass[row]), float(st.radius[row])
        size_m = 2 * radius
        rho = float(self._density[st.material[row]])
        # Tavares: the blow that broke it, in the frame of its damage; incremental: its energy above the threshold
        damage = float(c[DAMAGE][row]) if self.settings.damage_model == "tavares" else 0.0
        t10 = breakage_t10(float(c[BREAKAGE_ENERGY][row]), 1e3 * size_m, ore.distribution, ore.a_max, ore.b_prime,
                           min(damage, 1.0 - 1e-12))
        masses, sizes, fines = sample_fragments(mass, size_m, t10, rho, self.settings.min_fragment_size_m,
                                                rng=self.rng)
        center = st.position[row].copy()
        off, rad = self._obstacles_with(obstacles, center, radius, placed_x, placed_r)
        offsets, worst = place_fragments(center, radius, sizes / 2, self.rng, off, rad, tol, clearance=self.clearance)
        ok = np.isfinite(offsets[:, 0])
        self.max_fragment_overlap = max(self.max_fragment_overlap, worst)
        fragment_inertia = 0.4 * masses[ok] * (sizes[ok] / 2) ** 2
        v, w, _ = fragment_velocities(st.velocity[row], st.angular_velocity[row], offsets[ok], masses[ok],
                                      float(st.inertia[row]), fragment_inertia)
        before = 0.5 * mass * float(st.velocity[row] @ st.velocity[row]) + 0.5 * float(st.inertia[row]) * float(
            st.angular_velocity[row] @ st.angular_velocity[row])
        after = 0.5 * float(np.sum(masses[ok] * np.sum(v**2, axis=1))) + 0.5 * float(
            np.sum(fragment_inertia * np.sum(w**2, axis=1))) + 0.5 * (mass - masses[ok].sum()) * float(
            st.velocity[row] @ st.velocity[row])
        if before > 0:
            gain = (after - before) / before
            best = self.max_kinetic_energy_gain
            self.max_kinetic_energy_gain = gain if best is None else max(best, gain)
        self.fines.add_progeny(ore_k, fines, size_m, t10)
        if (~ok).any():
            self.pending.append(dict(masses=masses[~ok], sizes=sizes[~ok], ore=ore_k, material=int(st.material[row]),
                                     anchor=center, radius=radius, velocity=st.velocity[row].copy()))
        if not ok.any():
            return []
        pos = center + offsets[ok]
        placed_x.extend(pos)
        placed_r.extend(sizes[ok] / 2)
        return [(int(st.material[row]), ore_k + 1, pos, sizes[ok] / 2, v, w)]

    def _place_pending(self, obstacles, placed_x, placed_r, tol):
        """Pending fragments find places within their parent's radius of where it broke (a fragment of it that
        moved on lets the space free); those still without stay pending."""
        out, still = [], []
        for group in self.pending:
            center = group["anchor"]
            off, rad = self._obstacles_with(obstacles, center, group["radius"], placed_x, placed_r)
            offsets, worst = place_fragments(center, group["radius"], group["sizes"] / 2, self.rng, off, rad, tol,
                                             clearance=self.clearance)
            ok = np.isfinite(offsets[:, 0])
            self.max_fragment_overlap = max(self.max_fragment_overlap, worst)
            if ok.any():
                pos = center + offsets[ok]
                placed_x.extend(pos)
                placed_r.extend(group["sizes"][ok] / 2)
                n = int(ok.sum())
                out.append((group["material"], group["ore"] + 1, pos, group["sizes"][ok] / 2,
                            np.tile(group["velocity"], (n, 1)), np.zeros((n, 3))))
            if (~ok).any():
                still.append({**group, "masses": group["masses"][~ok], "sizes": group["sizes"][~ok]})
        self.pending = still
        return out

    # ------------------------------------------------------------------ accounts and records
    def rock_mass(self):
        """kg of breakable rocks in the DEM, per ore."""
        st = self.sim.state
        ore = st.columns[ORE]
        return np.array([float(st.mass[ore == k + 1].sum()) for k in range(len(self.ore_names))])

    def pending_mass(self):
        out = np.zeros(len(self.ore_names))
        for g in self.pending:
            out[g["ore"]] += float(g["masses"].sum())
        return out

    def mass_balance_relative_error(self):
        """|rocks + pending + fines - mass in| / mass in (all ores)."""
        total_in = float(self.mass_in.sum())
        held = float(self.rock_mass().sum() + self.pending_mass().sum() + self.fines.total)
        return abs(held - total_in) / total_in if total_in > 0 else 0.0

    def qualified_mass(self, size_m=None):
        """kg below ``size_m`` (default the settings' qualified size): rocks and pending fragments of a smaller
        diameter, and the fines finer than it."""
        size_m = self.settings.qualified_size_m if size_m is None else size_m
        st = self.sim.state
        rocks = (st.columns[ORE] > 0) & (2 * st.radius < size_m)
        pending = sum(float(g["masses"][g["sizes"] < size_m].sum()) for g in self.pending)
        return float(st.mass[rocks].sum()) + pending + self.fines.passing(size_m)

    def _record(self):
        st = self.sim.state
        ore = st.columns[ORE]
        n_ores = len(self.ore_names)
        psd = np.zeros((n_ores, self.size_edges.size - 1))
        d = 2 * st.radius
        for k in range(n_ores):
            sel = ore == k + 1
            psd[k] = np.histogram(d[sel], bins=self.size_edges[::-1], weights=st.mass[sel])[0][::-1]
        energy = st.columns[FRACTURE_ENERGY][ore > 0]
        hist = np.histogram(np.clip(energy, ENERGY_BIN_EDGES[0], ENERGY_BIN_EDGES[-1]), ENERGY_BIN_EDGES)[0]
        self._records.append(dict(time=self.sim.time, psd=psd, fines=self.fines.mass.copy(),
                                  pending=self.pending_mass(), counts=self.counts.copy(),
                                  replacements=self.replacements, worn_out=self.worn_out, abraded=self.abraded_kg,
                                  energy_hist=hist, qualified=self.qualified_mass(),
                                  balance=self.mass_balance_relative_error()))

    def summary(self):
        """The headline numbers (the keys of ``breakage_summary.json``); masses in kg of the simulated charge."""
        s = self.settings
        by_class = {cls: {out: int(self.counts[o, k]) for o, out in enumerate(OUTCOMES)}
                    for k, cls in enumerate(CONTACT_CLASSES)}
        return dict(
            mass_balance_relative_error=self.mass_balance_relative_error(),
            breakage_events=int(self.replacements), damage_events=int(self.counts[OUT_DAMAGED].sum()),
            collisions_below_minimum=int(self.counts[OUT_BELOW_MINIMUM].sum()), collisions_by_class=by_class,
            worn_out_rocks=int(self.worn_out), fragments_inserted=int(self.fragments_inserted),
            fines_kg=self.fines.total, fines_kg_by_component=dict(zip(self.ore_names, self.fines.mass.sum(axis=1).tolist())),
            qualified_size_m=s.qualified_size_m, qualified_mass_kg=self.qualified_mass(),
            rock_mass_kg=float(self.rock_mass().sum()), pending_fragment_kg=float(self.pending_mass().sum()),
            mass_in_kg=float(self.mass_in.sum()), abraded_kg=self.abraded_kg,
            rocks=int(np.count_nonzero(self.sim.state.columns[ORE] > 0)),
            max_fragment_overlap=self.max_fragment_overlap,
            max_kinetic_energy_gain_share=self.max_kinetic_energy_gain,
            min_fragment_size_m=s.min_fragment_size_m, damage_model=s.damage_model, energy_measure=s.energy_measure,
            split=s.split, simulated_s=float(self.sim.time))

    def to_dataset(self, attrs=None):
        """The records as an xarray Dataset (breakage.nc): rock size distribution, fines, pending mass, collisions
        by outcome and contact class, replacements, the charge's fracture-energy distribution, over time."""
        import xarray as xr

        r = self._records
        t = np.array([x["time"] for x in r])
        counts = np.array([x["counts"] for x in r], float)
        dt = np.diff(t, prepend=t[0] if t.size else 0.0)
        rate = np.zeros_like(counts)
        step = np.diff(counts, axis=0, prepend=counts[:1])
        ok = dt > 0
        rate[ok] = step[ok] / dt[ok][:, None, None]
        centers = np.sqrt(self.size_edges[:-1] * self.size_edges[1:])
        f_edges = self.fines.edges
        f_centers = np.where(f_edges[1:] > 0, np.sqrt(f_edges[:-1] * np.maximum(f_edges[1:], 1e-300)),
                             f_edges[:-1] / np.sqrt(2))
        e_centers = np.sqrt(ENERGY_BIN_EDGES[:-1] * ENERGY_BIN_EDGES[1:])
        ds = xr.Dataset(
            {"rock_mass_kg": (("time", "component", "size"), np.array([x["psd"] for x in r])),
             "fines_kg": (("time", "component", "fines_size"), np.array([x["fines"] for x in r])),
             "pending_fragment_kg": (("time", "component"), np.array([x["pending"] for x in r])),
             "collisions": (("time", "outcome", "contact_class"), counts),
             "collisions_per_s": (("time", "outcome", "contact_class"), rate),
             "breakage_events": ("time", np.array([x["replacements"] for x in r], float)),
             "worn_out_rocks": ("time", np.array([x["worn_out"] for x in r], float)),
             "abraded_kg": ("time", np.array([x["abraded"] for x in r])),
             "qualified_mass_kg": ("time", np.array([x["qualified"] for x in r])),
             "mass_balance_relative_error": ("time", np.array([x["balance"] for x in r])),
             "fracture_energy_count": (("time", "fracture_energy"), np.array([x["energy_hist"] for x in r], float)),
             "size_edges_m": ("size_edge", self.size_edges), "fines_size_edges_m": ("fines_size_edge", f_edges),
             "fracture_energy_edges_j_per_kg": ("fracture_energy_edge", ENERGY_BIN_EDGES)},
            coords={"time": t, "component": self.ore_names, "size": centers, "fines_size": f_centers,
                    "outcome": list(OUTCOMES), "contact_class": list(CONTACT_CLASSES), "fracture_energy": e_centers},
            attrs={"qualified_size_m": self.settings.qualified_size_m,
                   "min_fragment_size_m": self.settings.min_fragment_size_m,
                   "damage_model": self.settings.damage_model, **(attrs or {})})
        ds["time"].attrs["units"] = "s"
        ds["size"].attrs["units"] = "m"
        ds["fines_size"].attrs["units"] = "m"
        ds["fracture_energy"].attrs["units"] = "J/kg"
        return ds
