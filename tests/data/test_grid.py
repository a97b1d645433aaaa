import numpy as np
import pytest

from brdfval.data import grid


def test_sample_counts_match_the_paper():
    assert grid.N_UNIQUE_DIRECTIONS == 241
    # Section 5: 1 + 5*48 + (5*48*5*48)/2 + (5*48)/2
    assert grid.N_RECIPROCAL_SAMPLES == 1 + 5 * 48 + (5 * 48 * 5 * 48) // 2 + (5 * 48) // 2 == 29161
    positions = grid.reciprocal_positions()
    assert positions.shape == (29161, 4)
    assert len(np.unique(grid.reciprocal_sample_id(positions))) == 29161


def test_flat_index_hand_computed():
    assert grid.flat_index(0, 0, 0, 0, 0) == 0
    assert grid.flat_index(0, 0, 0, 0, 1) == 1
    assert grid.flat_index(0, 0, 0, 1, 0) == 48
    assert grid.flat_index(0, 0, 1, 0, 0) == 288
    assert grid.flat_index(0, 1, 0, 0, 0) == 288 * 48
    assert grid.flat_index(1, 0, 0, 0, 0) == 82944
    assert grid.flat_index(2, 5, 47, 5, 47) == 248831
    assert grid.flat_index(1, 2, 3, 4, 5) == 82944 + 288 * (48 * 2 + 3) + 48 * 4 + 5


def test_direction_index_round_trip_and_wrap():
    ti, pi = grid.direction_to_index([30.0, 45.0, 0.0, 15.0], [352.5, 360.0, 100.0, -7.5])
    assert ti.tolist() == [2, 3, 0, 1]
    assert pi.tolist() == [47, 0, 0, 47]
    theta, phi = grid.index_to_direction(3, 50)
    assert (theta, phi) == (45.0, 15.0)
    with pytest.raises(ValueError, match="outside the grid"):
        grid.direction_to_index(85.0, 0.0)
    # the boundary the message names: 82.5 rounded half to even gave theta index 6 of a 6-row grid
    assert grid.direction_to_index(82.49, 0.0)[0] == 5
    for theta in (82.5, float("nan"), -0.5):
        with pytest.raises(ValueError, match=r"outside the grid \[0, 82\.5\)"):
            grid.direction_to_index(theta, 0.0)
    with pytest.raises(ValueError, match="azimuth nan deg is not a finite angle"):
        grid.direction_to_index(30.0, float("nan"))


def test_canonical_positions_merge_reciprocal_twins_and_theta0_copies():
    a = grid.canonical_positions([[3, 5, 1, 7], [1, 7, 3, 5], [0, 17, 2, 3], [2, 3, 0, 40]])
    assert a[0].tolist() == a[1].tolist() == [1, 7, 3, 5]
    assert a[2].tolist() == a[3].tolist() == [0, 0, 2, 3]
    ids = grid.reciprocal_sample_id([[0, 0, 0, 0], [0, 0, 1, 0], [1, 0, 1, 0], [5, 47, 5, 47]])
    assert ids.tolist() == [0, 1, 241, 29160]
    with pytest.raises(ValueError, match="outside"):
        grid.canonical_positions([[6, 0, 0, 0]])
