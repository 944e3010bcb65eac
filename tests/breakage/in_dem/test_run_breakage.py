"""A mill run with breakage through the run layer: the results folder, and a resumed run with the same numbers."""

import json

import numpy as np
import pytest

from millsim.run import MillRun
from millsim.spectra import read_spectra_netcdf

from .test_case_breakage import demo

WEAK_ORE = """[ore]
name = "weak test ore"
source = "seed 002 Table 1 at a fortieth of its fracture energy, for a test that must see rocks break at once"
[tavares]
e_inf_j_per_kg = 1.1
d0_mm = 4.3
phi = 1.28
sigma = 0.46
gamma = 3.0
A = 60.4
b_prime = 0.051
"""


@pytest.fixture(scope="module")
def short_case(tmp_path_factory):
    ore = tmp_path_factory.mktemp("ore") / "weak.toml"
    ore.write_text(WEAK_ORE)
    return demo(**{"breakage.ores": {"ore": str(ore)}, "breakage.abrasion_rate": "1e-4 kg/J",
                   "run.settle": "0.2 s", "run.warmup": "0.2 s", "run.simulated": "0.6 s", "run.vtk_every": "0.3 s",
                   "run.checkpoint_every": "0.3 s"})


def test_a_run_with_breakage_writes_its_results_and_resumes_to_the_same_numbers(short_case, tmp_path):
    whole = MillRun(short_case, tmp_path / "whole").run()
    b = whole.breakage_summary
    assert b["breakage_events"] >= 3 and b["fragments_inserted"] >= 3 and b["abraded_kg"] > 0
    assert b["mass_balance_relative_error"] < 1e-13
    folder = tmp_path / "whole"
    on_disk = json.loads((folder / "breakage_summary.json").read_text())
    assert on_disk["qualified_mass_kg"] == b["qualified_mass_kg"] and on_disk["seed"] == short_case.run.seed
    ds = read_spectra_netcdf(folder / "breakage.nc")
    assert ds.rock_mass_kg.dims == ("time", "component", "size")
    total = ds.rock_mass_kg.sum(("component", "size")) + ds.fines_kg.sum(("component", "fines_size")) \
        + ds.pending_fragment_kg.sum("component")
    np.testing.assert_allclose(total.values, b["mass_in_kg"], rtol=1e-13)  # at every record
    for name in ("size_distribution", "accounts", "collisions", "fracture_energy"):
        assert (folder / f"breakage_{name}.png").stat().st_size > 10_000
    frames = sorted((folder / "vtk").glob("particles_*.vtu"))
    assert frames and b"fracture_energy_j_per_kg" in frames[-1].read_bytes()

    stopped = MillRun(short_case, tmp_path / "resumed")
    assert stopped.advance(until=0.5) is False  # checkpointed at 0.5 s, with fragments in the charge
    resumed = MillRun.resume(tmp_path / "resumed")
    resumed.advance()
    again = resumed.result().breakage_summary
    for key in ("breakage_events", "fragments_inserted", "qualified_mass_kg", "fines_kg", "damage_events"):
        assert again[key] == b[key], key
    assert resumed.result().summary.net_power_w == whole.summary.net_power_w
