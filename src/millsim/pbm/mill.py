"""The population balance of a case: its [pbm], [feed] and [grate] sections on a DEM run's spectra.

``pbm_from_case(case, spectra)`` builds the :class:`PopulationBalance`; ``run_pbm(case, spectra,
net_power_w)`` solves it over ``pbm.duration`` and returns a :class:`PbmResult`.
"""

from __future__ import annotations

import math

import numpy as np

from millsim._validation import InputError, require_positive
from millsim.breakage.ores import load_ore
from millsim.pbm.discharge import GrateDischarge
from millsim.pbm.from_spectra import BedCapture, environment_from_spectra
from millsim.pbm.grid import PbmGrid, sqrt2_size_edges_mm
from millsim.pbm.model import BedsOverloaded, Feed, PopulationBalance
from millsim.pbm.operators import OreBreakage, build_operators
from millsim.pbm.result import PbmResult


def with_default_pbm(case):
    """``case`` with the [pbm] section of the embedded batch grinding case (``millsim simulate``) added."""
    import tomllib

    from millsim.case import default_grinding_case_text, load_case

    data = tomllib.loads(case.resolved_toml())
    data["pbm"] = tomllib.loads(default_grinding_case_text())["pbm"]
    import tomli_w

    return load_case(tomli_w.dumps(data))


def grid_from_case(case):
    p = case.pbm
    edges = sqrt2_size_edges_mm(p.top_size * 1e3, p.bottom_size * 1e3)
    dem_cut = 0.0
    if case.charge.ore_filling > 0 and case.grate is not None:
        dem_cut = case.grate.aperture * 1e3  # rocks above the grate are bodies in the DEM
    ratios = np.geomspace(0.02, 10.0, p.energy_classes - 1)
    return PbmGrid(tuple(edges), tuple(c.name for c in p.components), tuple(ratios), dem_cut)


def ores_from_case(case):
    out = []
    for c in case.pbm.components:
        try:
            out.append(OreBreakage.from_ore(load_ore(c.ore)))
        except InputError as err:
            raise InputError(f"pbm.components ({c.name}): {err}") from None
    return out


def size_fractions_from_passing(grid, sizes_mm, passing_percent):
    """Mass fractions on the grid's classes from a cumulative % passing curve (log-linear between sieves)."""
    s = np.asarray(sizes_mm, float)
    p = np.asarray(passing_percent, float) / 100.0
    edges = np.asarray(grid.size_edges_mm)
    with np.errstate(divide="ignore"):
        log_e = np.log(np.where(edges > 0, edges, 1e-300))
    order = np.argsort(s)
    cum = np.interp(log_e, np.log(s[order]), p[order], left=p[order][0], right=1.0)
    cum[0] = 1.0
    cum[-1] = 0.0
    frac = -np.diff(cum)
    if frac.sum() <= 0:
        raise InputError("the size distribution puts no mass in the size classes")
    return frac / frac.sum()


def mean_solid_density(case):
    """The feed's solid density (kg/m3): the components' densities weighted by their shares."""
    return sum(c.density * c.share for c in case.pbm.components)


def mill_volume_m3(case):
    """The cylinder's volume inside the liner, pi D^2 / 4 L (m3)."""
    return math.pi * case.mill.diameter**2 / 4.0 * case.mill.length


def batch_charge_mass_kg(case):
    """Ore in a batch mill: pbm.powder_filling of the ball bed's voids, the ore bed at the case's porosity."""
    eps = case.charge.porosity
    volume = mill_volume_m3(case)
    density = mean_solid_density(case)
    return case.pbm.powder_filling * case.charge.ball_filling * volume * eps * (1.0 - eps) * density


def _mean_ball_diameter_m(case):
    """Mass-weighted mean ball diameter of the case's charge (m); None without balls."""
    ch = case.charge
    if ch.ball_filling <= 0:
        return None
    sizes = np.asarray(ch.ball_sizes, float)
    if ch.ball_charge != "sizes" or ch.ball_mass_fractions is None:
        return float(sizes.mean())
    w = np.asarray(ch.ball_mass_fractions, float)
    return float((w * sizes).sum() / w.sum())


def pbm_from_case(case, spectra):
    """The :class:`PopulationBalance` of ``case`` (with a [pbm] section) on the spectra Dataset of its DEM run."""
    if case.pbm is None:
        raise InputError("the case has no [pbm] section: add one (mode, components, top_size, ...) to run the "
                         "population balance")
    p = case.pbm
    grid = grid_from_case(case)
    length = case.simulated_length()
    if spectra.attrs.get("case") not in (None, "", case.name):
        raise InputError(f"the spectra come from case {spectra.attrs.get('case')!r}, not {case.name!r}: run the "
                         "population balance on the spectra of its own DEM run")
    capture = BedCapture(p.capture_porosity, p.capture_layers, p.bed_energy_share, p.unsuccessful_share,
                         p.rock_bed_energy_share)
    env = environment_from_spectra(spectra, grid, [c.density for c in p.components], capture,
                                   length_scale=case.mill.length / length, abrasion_rate_kg_per_j=p.abrasion_rate,
                                   measure=p.energy_measure, ball_diameter_m=_mean_ball_diameter_m(case),
                                   superficial_rate_m2_per_kwh=p.superficial_breakage_rate * 3.6e6)
    ops = build_operators(grid, ores_from_case(case), env, minimum_energy_ratio=p.minimum_energy_ratio)
    feed = discharge = None
    if p.mode == "continuous":
        fr = size_fractions_from_passing(grid, np.asarray(case.feed.sizes) * 1e3, case.feed.passing)
        feed = Feed(case.feed.rate, tuple(c.share for c in p.components), np.tile(fr, (grid.n_components, 1)))
        discharge = grate_discharge_from_case(case)
    return PopulationBalance(ops, feed, discharge)


def feed_rate_for_dem_charge(case, spectra, dem_size_kg):
    """The case with the feed rate whose steady state holds ``dem_size_kg`` of DEM-size rock, and that steady state.

    Returns (case, population balance, steady hold-up). The DEM-size classes lie above the grate (never
    discharged) and are fed by the feed and by coarser DEM-size classes at rates per kilogram that do not depend
    on the hold-up, so their steady mass is proportional to the feed rate: one steady state at the case's rate
    gives the rate for ``dem_size_kg``. The feed's water is scaled with its solids (the same % solids). This is
    the throughput that keeps a given filling (of the DEM run that gave ``spectra``) at steady state.
    """
    require_positive("dem_size_kg", dem_size_kg)
    if case.pbm is None or case.pbm.mode != "continuous":
        raise InputError("the feed rate for a charge needs a continuous mill: set pbm.mode = \"continuous\" with "
                         "[feed] and [grate]")

    def at(factor):
        feed = {"feed.rate": f"{case.feed.rate * factor!r} kg/s"}
        if case.feed.water is not None:
            feed["feed.water"] = f"{case.feed.water * factor!r} m3/s"
        return case.with_overrides(feed)

    grid = grid_from_case(case)
    if not np.any(grid.dem_size):
        raise InputError("the case has no DEM-size classes (pbm.top_size above the grate aperture): nothing holds "
                         "a DEM charge")
    trial = 1.0
    for _ in range(8):  # where the beds cannot break the case's feed, a tenth of it first
        try:
            w = pbm_from_case(at(trial), spectra).steady_state()
            break
        except BedsOverloaded:
            trial /= 10.0
    else:
        raise InputError("no steady state even at 1e-8 of the case's feed rate: the beds cannot break the feed")
    held = float((w.reshape(grid.shape).sum(axis=(0, 2)) * grid.dem_size).sum())
    scale = trial * dem_size_kg / held
    scaled = at(scale)
    pb = pbm_from_case(scaled, spectra)
    return scaled, pb, pb.steady_state(w_bed_guess_kg=pb.bed_mass(w) * scale / trial)


def grate_discharge_from_case(case):
    """The case's :class:`GrateDischarge`: d_max as given, or from the slurry flow through the grate.

    From the slurry (grate.open_area): at steady state the grate passes the feed's water and its solids
    (pebble ports aside), Q = feed.water + feed.rate / rho (rho the components' mean solid density), and
    d_max = Q / (J_s V) with J_s from Morrell & Stephenson (1996) at Q (:meth:`GrateDischarge.from_slurry_flow`),
    V the cylinder's volume inside the liner.
    """
    g = case.grate
    grate = dict(fine_size_mm=g.fine_size * 1e3, grate_aperture_mm=g.aperture * 1e3,
                 pebble_port_mm=None if g.pebble_port_size is None else g.pebble_port_size * 1e3,
                 pebble_port_share=g.pebble_port_share)
    if g.max_discharge_rate is not None:
        return GrateDischarge(g.max_discharge_rate, **grate)
    flow_m3_per_h = 3600.0 * (case.feed.water + case.feed.rate / mean_solid_density(case))
    return GrateDischarge.from_slurry_flow(flow_m3_per_h, mill_volume_m3(case), g.open_area, g.radial_position,
                                           case.speed_fraction_critical(), case.mill.diameter, **grate)


def initial_holdup(case, pb):
    """Batch: the ore charge (pbm.initial_sizes, equal mass per class); continuous: the mill full of feed at
    the batch charge's mass, as a first guess the dynamics forget."""
    grid = pb.grid
    p = case.pbm
    mass = batch_charge_mass_kg(case)
    if p.mode == "continuous":
        fr = pb.feed.size_fractions[0]
    else:
        fr = np.zeros(grid.n_sizes)
        if p.initial_sizes is None:
            fr[0] = 1.0
        else:
            big, small = (x * 1e3 for x in p.initial_sizes)
            inside = (grid.upper_mm <= big * (1 + 1e-9)) & (grid.lower_mm >= small * (1 - 1e-9))
            if not np.any(inside):
                inside = grid.size_index(np.array([big])) == np.arange(grid.n_sizes)
            fr[inside] = 1.0 / inside.sum()
    return pb.initial_state(size_fractions=fr, mass_kg=mass, component_shares=[c.share for c in p.components])


def run_pbm(case, spectra, net_power_w=None, observer=None):
    """Solve the population balance of ``case`` on ``spectra`` over pbm.duration; a :class:`PbmResult`."""
    pb = pbm_from_case(case, spectra)
    p = case.pbm
    w0 = initial_holdup(case, pb)
    times = np.linspace(0.0, p.duration, p.outputs)
    if observer is not None:
        observer.message("info", f"population balance: {pb.grid.n_sizes} sizes x {pb.grid.n_energy} fracture-energy classes "
                         f"x {pb.grid.n_components} component(s), {p.mode}, {p.duration:g} s")
    traj = pb.integrate(w0, p.duration, times)
    steady = None
    if p.mode == "continuous":
        steady = pb.steady_state(w_bed_guess_kg=pb.bed_mass(traj.holdup_kg[-1].ravel()))
    return PbmResult.from_trajectory(case, pb, traj, net_power_w=net_power_w, steady=steady,
                                     source=dict(spectra.attrs))
