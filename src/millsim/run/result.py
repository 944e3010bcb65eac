"""What a finished mill run returns: a typed summary, the power trace, spectra and velocity field, a final snapshot.

Everything here is plain data (dataclasses, numpy arrays, xarray Datasets); :meth:`RunResult.to_folder`
writes the results folder of ``millsim run``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class RunSummary:
    """The headline numbers of a run (the keys of ``summary.json``). Powers in W for the simulated length and
    kW for the whole mill; angles in degrees counter-clockwise from the horizontal (Morrell's convention)."""

    case: str
    case_file: str
    case_parameters: dict
    case_hash: str
    millsim_version: str
    seed: int
    n_particles: int
    ball_filling: float
    ore_filling: float
    time_step_s: float
    simulated_s: float
    warmup_s: float
    warmup: str  # "auto" or "fixed"
    warmup_reached_steady: bool | None
    wall_s: float
    numba_threads: int  # the numbers are reproducible for one seed and one thread count
    speed_fraction_critical: float
    steady_state_at_s: float | None
    toe_angle_deg: float | None
    shoulder_angle_deg: float | None
    net_power_w: float
    net_power_w_stderr: float
    net_power_w_per_m: float
    net_power_kw: float
    net_power_kw_stderr: float
    power_averaged_over_revolutions: int
    collisions: int
    dissipated_energy_j: float
    spectra_revolutions: int
    energy_balance: float
    collision_frequency_per_s: dict
    E80_total_j: dict
    model_cross_checks: dict = field(default_factory=dict)
    drive_input_power_kw: float | None = None  # with [drive] losses only

    def to_dict(self):
        out = dataclasses.asdict(self)
        if out["drive_input_power_kw"] is None:
            del out["drive_input_power_kw"]
        return out

    def __getitem__(self, key):
        return self.to_dict()[key]

    def keys(self):
        return self.to_dict().keys()


@dataclass
class ChargeSnapshot:
    """The charge at one instant: positions (m), velocities (m/s), radii (m), particle types and the liner's angle."""

    time_s: float
    position: np.ndarray
    velocity: np.ndarray
    radius: np.ndarray
    kind: np.ndarray  # particle types: 0 ball, 1 rock
    liner_angle_rad: float


@dataclass
class RunResult:
    """A finished run: ``summary``, ``power`` (the power trace and centre of mass over time), ``spectra``
    (collision energy spectra), ``velocity_field`` (mean velocity and solids fraction), ``snapshot`` (the
    charge at the end) and the resolved ``case``."""

    case: object
    summary: RunSummary
    power: object  # xarray.Dataset
    spectra: object  # xarray.Dataset
    velocity_field: object  # xarray.Dataset
    snapshot: ChargeSnapshot
    averaging_started_s: float  # simulated time (s) from which power and spectra were averaged
    toe_shoulder_rad: tuple  # (toe, shoulder), NaN where the charge has none
    breakage_summary: dict | None = None  # with a [breakage] section: the keys of breakage_summary.json
    breakage: object = None  # and the breakage records over time (xarray.Dataset, breakage.nc)

    def to_folder(self, folder, figures=True):
        """Write the results folder: case.toml, summary.json, spectra.nc, spectra_summary.json, timeseries.nc,
        velocity_field.nc, with breakage breakage_summary.json and breakage.nc, and (``figures``) the PNG figures.
        Each file is written atomically."""
        from millsim.io.atomic import write_json_atomic, write_text_atomic
        from millsim.spectra import write_spectra_netcdf, write_spectra_summary

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        write_text_atomic(folder / "case.toml", self.case.resolved_toml())
        write_spectra_netcdf(self.spectra, folder / "spectra.nc")
        write_spectra_netcdf(self.power, folder / "timeseries.nc")
        write_spectra_summary(self.spectra, folder / "spectra_summary.json")
        write_json_atomic(folder / "summary.json", self.summary.to_dict())
        write_spectra_netcdf(self.velocity_field, folder / "velocity_field.nc")
        if self.breakage is not None:
            write_json_atomic(folder / "breakage_summary.json", self.breakage_summary)
            write_spectra_netcdf(self.breakage, folder / "breakage.nc")
        if figures:
            from millsim.plots.run import plot_run

            plot_run(self, folder)
        return folder
