import pytest

from millsim._validation import InputError
from millsim.breakage import list_ores, load_ore


def test_library_holds_the_seed_ores_with_their_sources():
    names = list_ores()
    for name in ("seed002-sag-ore", "lvov-chitalov-m1", "lvov-chitalov-m2", "lvov-chitalov-t1"):
        assert name in names
        assert load_ore(name).ore.source


def test_seed001_table1_values():
    m1 = load_ore("lvov-chitalov-m1").jk
    assert (m1.A, m1.b, m1.ta) == (76.0, 2.81, 1.23)
    t1 = load_ore("lvov-chitalov-t1").jk
    assert t1.A * t1.b == pytest.approx(t1.Axb, abs=0.01)


def test_seed002_distribution_from_library():
    tav = load_ore("seed002-sag-ore").tavares
    assert tav.distribution().median(50.0) == pytest.approx(46.84, abs=0.01)
    assert (tav.A, tav.b_prime, tav.gamma) == (60.4, 0.051, 3.0)


def test_unknown_ore_lists_valid_names():
    with pytest.raises(InputError, match="seed002-sag-ore"):
        load_ore("unobtainium")


def test_own_ore_file_and_its_errors(tmp_path):
    good = tmp_path / "mine.toml"
    good.write_text('[ore]\nname="mine"\nsource="lab"\n[tavares]\ne_inf_j_per_kg=100\nd0_mm=2\nphi=1\n'
                    'sigma=0.5\ngamma=2\nA=50\nb_prime=0.03\n')
    assert load_ore(good).tavares.e_inf_j_per_kg == 100
    bad = tmp_path / "bad.toml"
    bad.write_text(good.read_text().replace("A=50", "A=150"))
    with pytest.raises(InputError, match="tavares.A"):
        load_ore(bad)
