"""Mixing measures of seed 003 on arrangements whose answer is known."""

import numpy as np
import pytest

from millsim._validation import InputError
from millsim.spectra import radial_distribution, section_rsd, unsuccessful_collisions


def test_rsd_zero_for_one_particle_per_cell():
    centres = (np.arange(10) + 0.5) / 10 * 2 - 1  # cell centres of a 10 x 10 grid over [-1, 1]
    x, y = np.meshgrid(centres, centres)
    assert section_rsd(x.ravel(), y.ravel(), 1.0, 10) == 0.0


def test_rsd_of_two_cells_with_one_and_three():
    x = np.array([-0.5, 0.5, 0.5, 0.5])
    y = np.array([-0.5, 0.5, 0.5, 0.5])
    # counts 1 and 3: sigma / mean = 1 / 2
    assert section_rsd(x, y, 1.0, 2) == pytest.approx(0.5, rel=1e-14)


def test_rsd_needs_two_occupied_cells_and_a_valid_grid():
    assert np.isnan(section_rsd([0.1], [0.1], 1.0, 4))
    with pytest.raises(InputError, match="n_cells"):
        section_rsd([0.1], [0.1], 1.0, 1)


def test_radial_distribution_by_class():
    r = np.array([0.25, 0.25, 0.75, 0.75, 0.75])
    angle = np.linspace(0, 2, r.size)
    frac, edges = radial_distribution(r * np.cos(angle), r * np.sin(angle), 1.0, [0, 0, 1, 1, 0], 2, n_bins=4)
    np.testing.assert_allclose(frac[0], [0, 2 / 3, 0, 1 / 3])
    np.testing.assert_allclose(frac[1], [0, 0, 0, 1])
    np.testing.assert_allclose(edges, [0, 0.25, 0.5, 0.75, 1.0])


def test_unsuccessful_ball_ball_collision_without_a_rock_in_the_nip():
    R, r = 0.02, 0.002
    ball_i = [[-R, 0, 0, R]]
    ball_j = [[R, 0, 0, R]]
    # a rock touching both balls beside their contact point: at distance R + r from both centres
    h = np.sqrt((R + r) ** 2 - R**2)
    caught = unsuccessful_collisions(ball_i, ball_j, [[0, h, 0]], [r])
    assert caught.tolist() == [False]
    # the same rock 3 rock radii further out touches neither
    free = unsuccessful_collisions(ball_i, ball_j, [[0, h + 3 * r, 0]], [r])
    assert free.tolist() == [True]
    # no rocks at all
    assert unsuccessful_collisions(ball_i, ball_j, np.zeros((0, 3)), np.zeros(0)).tolist() == [True]


def test_unsuccessful_collisions_across_the_periodic_boundary():
    R, r = 0.02, 0.002
    h = np.sqrt((R + r) ** 2 - R**2)
    # balls meet at z = 0.001 of a box [0, 0.1); the rock sits at z = 0.099 + ... i.e. just across the boundary
    ball_i = [[-R, 0, 0.001, R]]
    ball_j = [[R, 0, 0.001, R]]
    rock = [[0, 0, 0.001 + 0.1 - h]]  # h below the contact point, written on the far side of the box
    assert unsuccessful_collisions(ball_i, ball_j, rock, [r], box_z=(0.0, 0.1)).tolist() == [False]
    assert unsuccessful_collisions(ball_i, ball_j, rock, [r]).tolist() == [True]  # without the periodic box


def test_bad_mixing_options_name_the_field():
    with pytest.raises(InputError, match="n_bins"):
        radial_distribution([0.1], [0.1], 1.0, [0], 1, n_bins=0)
    with pytest.raises(InputError, match="radius"):
        radial_distribution([0.1], [0.1], -1.0, [0], 1)
    with pytest.raises(InputError, match="gap_fraction"):
        unsuccessful_collisions([[0, 0, 0, 0.01]], [[0.02, 0, 0, 0.01]], [[0, 0.01, 0]], [0.002], gap_fraction=-1)
