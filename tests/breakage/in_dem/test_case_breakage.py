"""The case's [breakage] section: bad input named, the demo's settings reach the DEM, results written."""

import json
from pathlib import Path

import pytest

from millsim._validation import InputError
from millsim.case import build_mill, load_case

DEMO = Path(__file__).parents[3] / "examples" / "breakage_demo.toml"


def demo(**overrides):
    return load_case(DEMO).with_overrides(overrides) if overrides else load_case(DEMO)


@pytest.mark.parametrize("overrides, message", [
    ({"breakage.ores": {"steel": "seed002-sag-ore", "ore": "demo-soft-ore"}}, "only rocks break"),
    ({"breakage.ores": {"liner": "seed002-sag-ore"}}, "no ore for the rocks' material 'ore'"),
    ({"breakage.min_fragment_size": "30 mm"}, "must not exceed the smallest rock"),
    ({"breakage.abrasion_rate": "-1e-5 kg/J"}, "breakage.abrasion_rate"),
    ({"breakage.ores": {}}, "breakage.ores is empty"),
    ({"breakage.elastic_threshold": "-1 J/kg"}, "breakage.elastic_threshold"),
    ({"breakage.moduli": {"ore": "0 Pa"}}, "breakage.moduli.ore"),
    ({"breakage.damage_model": "weibull"}, "damage_model"),
    ({"breakage.interval": "0 s"}, "breakage.interval"),
    ({"breakage.interval": "5 s"}, r"breakage.interval .* \(0, 1\] s"),
    ({"breakage.absorption_efficiency": 1.5}, "absorption_efficiency"),
])
def test_bad_breakage_input_names_the_field(overrides, message):
    with pytest.raises(InputError, match=message):
        demo(**overrides)


def test_an_ore_that_is_not_in_the_library_is_refused_with_the_valid_names():
    with pytest.raises(InputError, match=r"breakage.ores.ore: .*valid names: .*seed002-sag-ore"):
        build_mill(demo(**{"breakage.ores": {"ore": "granite"}}))


def test_the_demo_case_gives_each_rock_its_fracture_energy_and_writes_back_its_units():
    case = demo()
    text = case.resolved_toml()
    assert 'ore = "50000 MPa"' in text and 'abrasion_rate = "2e-05 kg/J"' in text
    assert load_case(text).breakage == case.breakage
    model = build_mill(case)
    bk, st = model.breakage, model.sim.state
    rocks = st.particle_type == 1
    assert bk is not None and rocks.sum() > 100
    energy = st.columns["fracture_energy_j_per_kg"][rocks]
    d_mm = 2e3 * st.radius[rocks]
    e50 = 11.2 * (1 + (4.3 / d_mm) ** 1.28)  # demo-soft-ore: E50(d) of seed 002's law at e_inf 11.2 J/kg
    import numpy as np

    ratio = np.log(energy / e50)
    assert abs(np.median(ratio)) < 0.1 and ratio.std() == pytest.approx(0.46, rel=0.15)  # lognormal, sigma 0.46
    assert model.sim.expected_bodies == [(0.005, "ore")]
    assert json.dumps(bk.summary())  # plain data


def test_the_materials_real_moduli_share_the_energy_unless_breakage_moduli_says_otherwise():
    import numpy as np

    real = {"materials.steel.real_youngs_modulus": "200 GPa", "materials.ore.real_youngs_modulus": "50 GPa",
            "materials.liner.real_youngs_modulus": "200 GPa"}
    given = build_mill(demo()).breakage._compliance  # breakage.moduli = steel 200, ore 50, liner 200 GPa
    from_materials = build_mill(demo(**real, **{"breakage.moduli": {}})).breakage._compliance
    np.testing.assert_array_equal(from_materials, given)
    softened = build_mill(demo(**{"breakage.moduli": {}})).breakage._compliance
    assert np.all(softened > 10 * given)  # the DEM's 500 MPa
    overridden = build_mill(demo(**real, **{"breakage.moduli": {"ore": "5 GPa"}})).breakage._compliance
    ore = build_mill(demo()).sim.materials.index("ore")
    assert overridden[ore] == pytest.approx(10 * given[ore], rel=1e-12)
