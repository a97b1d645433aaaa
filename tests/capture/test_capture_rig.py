"""Rig kinematics, forbidden zone, limits, motion profile and rig files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfval.capture.planner import bonn_directions, grid_directions
from brdfval.capture.rig import Rig, separation_deg, travel_time
from brdfval.data.grid import reciprocal_positions
from brdfval.errors import BRDFFormatError, BRDFValueError


def _same_direction(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle-aware equality of (theta, phi) pairs (azimuth ignored at theta = 0)."""

    def vec(t, p):
        t, p = np.radians(t), np.radians(p)
        return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)

    ok_i = np.abs(vec(a[:, 0], a[:, 1]) - vec(b[:, 0], b[:, 1])).max(axis=1) < 1e-9
    ok_v = np.abs(vec(a[:, 2], a[:, 3]) - vec(b[:, 2], b[:, 3])).max(axis=1) < 1e-9
    return ok_i & ok_v


def test_kinematics_round_trip_over_the_whole_grid():
    rig = Rig.default()
    dirs = grid_directions(reciprocal_positions())
    axes, nudged = rig.axis_positions(dirs)
    back = rig.directions(axes)
    assert _same_direction(back[~nudged], dirs[~nudged]).all()
    # nudged pairs are what the rig reaches for the nudged directions, not the nominal ones
    assert _same_direction(back[nudged], rig.nudge(dirs[nudged])).all()
    assert not _same_direction(back[nudged], dirs[nudged]).any()


def _vec(t, p):
    t, p = np.radians(t), np.radians(p)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)


def test_forbidden_zone_is_left_at_exactly_the_minimum_separation():
    rig = Rig.default()
    dirs = np.array([[30, 90, 30, 90], [0, 0, 0, 0], [75, 0, 75, 0], [15, 0, 15, 7.5], [45, 0, 30, 0]])
    axes, nudged = rig.axis_positions(dirs)
    assert nudged.tolist() == [True, True, True, True, False]
    sep = separation_deg(axes[:, 1], axes[:, 2], axes[:, 3])
    assert np.allclose(sep[nudged], rig.min_separation_deg, atol=1e-6)
    assert sep[~nudged][0] == pytest.approx(15.0)
    # the bisector of light and camera is kept (first-order error cancels by reciprocity)
    moved = rig.nudge(dirs[nudged])
    bis = _vec(dirs[nudged][:, 0], dirs[nudged][:, 1]) + _vec(dirs[nudged][:, 2], dirs[nudged][:, 3])
    bis_new = _vec(moved[:, 0], moved[:, 1]) + _vec(moved[:, 2], moved[:, 3])
    cos = (bis * bis_new).sum(1) / np.linalg.norm(bis, axis=1) / np.linalg.norm(bis_new, axis=1)
    assert np.allclose(cos, 1.0)
    # retro-reflection at 30 deg: both arms move by half the separation, symmetric in elevation
    assert moved[0, [0, 2]] == pytest.approx([30 - 1.5, 30 + 1.5]) or moved[0, [0, 2]] == pytest.approx(
        [31.5, 28.5]
    )
    # the simultaneous-move model: retro-reflection of every grid pair is measurable
    all_axes, all_nudged = rig.axis_positions(grid_directions(reciprocal_positions()))
    assert (
        separation_deg(all_axes[:, 1], all_axes[:, 2], all_axes[:, 3]) >= rig.min_separation_deg - 1e-6
    ).all()
    assert 241 <= all_nudged.sum() < 1000


def test_software_limits_refuse_unreachable_targets_with_the_axis_named():
    rig = Rig.default()
    with pytest.raises(BRDFValueError, match="camera_elevation"):
        rig.axis_positions([[30, 0, 88, 0]])
    with pytest.raises(BRDFValueError, match="light_elevation"):
        rig.axes[1].check(-1.0)


def test_trapezoidal_profile_times():
    # triangular below v^2/a, trapezoidal above, continuous at the switch
    assert travel_time(1.0, 10.0, 1.0) == pytest.approx(2.0)
    assert travel_time(100.0, 10.0, 1.0) == pytest.approx(20.0)
    assert travel_time(0.0, 5.0, 2.0) == 0.0
    v, a = 6.0, 4.0
    assert travel_time(v * v / a * (1 - 1e-9), v, a) == pytest.approx(travel_time(v * v / a, v, a))
    rig = Rig.default()
    t = rig.move_time(np.zeros(4), np.array([0, 10, 0, 0]))
    assert t == pytest.approx(float(travel_time(10, rig.axes[1].max_speed, rig.axes[1].accel)) + rig.settle_s)
    assert rig.move_time(np.ones(4), np.ones(4)) == 0.0


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_rig_file_overrides_defaults(tmp_path, suffix):
    path = tmp_path / f"rig{suffix}"
    if suffix == ".json":
        path.write_text(
            json.dumps(
                {"name": "bench", "accuracy_deg": 0.01, "axes": [{"name": "platform", "max_speed": 40.0}]}
            )
        )
    else:
        path.write_text(
            'name = "bench"\naccuracy_deg = 0.01\n[[axes]]\nname = "platform"\nmax_speed = 40.0\n'
        )
    rig = Rig.from_file(path)
    assert rig.name == "bench" and rig.accuracy_deg == 0.01
    assert rig.axes[0].max_speed == 40.0 and rig.axes[1] == Rig.default().axes[1]
    assert Rig.from_dict(rig.to_dict()) == rig
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"wheels": 3}))
    with pytest.raises(BRDFFormatError, match="wheels"):
        Rig.from_file(bad)


def test_bonn_directions_are_81_by_81():
    d = bonn_directions()
    assert d.shape == (6561, 4)
    assert len(np.unique(d, axis=0)) == 6561
    assert sorted(np.unique(d[:, 0]).tolist()) == [0, 15, 30, 45, 60, 75]


@pytest.mark.parametrize(
    "line, words",
    [
        ("steps_per_degree = 0", r"axis 'platform': steps_per_degree = 0 is not a positive finite number"),
        ("max_deg = 1e400", r"axis 'platform': max_deg = inf is not a finite number"),
        ("min_deg = 200.0", r"axis 'platform': max_deg = 180.0 is not above min_deg = 200.0"),
        ("accel = nan", r"axis 'platform': accel = nan is not a positive"),
        ("home_deg = -inf", r"axis 'platform': home_deg = -inf is not a finite number"),
    ],
)
def test_a_rig_file_value_that_cannot_drive_an_axis_is_named(tmp_path, line, words):
    """Each value a move time, a limit or a step count is computed from is checked by name (a zero
    steps_per_degree was an internal error, an infinite range was accepted)."""
    path = tmp_path / "rig.toml"
    path.write_text(f'name = "bench"\n[[axes]]\nname = "platform"\n{line}\n')
    with pytest.raises(BRDFFormatError, match=rf"rig.toml: does not describe a rig .*{words}"):
        Rig.from_file(path)
    path.write_text('name = "bench"\nsettle_s = -1.0\n')
    with pytest.raises(BRDFFormatError, match=r"settle_s = -1.0 is not a finite number >= 0"):
        Rig.from_file(path)


def test_a_misspelt_axis_name_among_named_entries_is_refused(tmp_path):
    """Entries naming default axes update them; an entry of another name takes the axis in its
    position. Mixed, a misspelt name put its values on another axis (here the platform's steps
    per degree on the light elevation, entry 1); now refused by entry. A rig of its own names
    (none a default one) still gives its axes by position."""
    path = tmp_path / "rig.toml"
    path.write_text('[[axes]]\nname = "camera_elevation"\nmax_speed = 2.0\n'
                    '[[axes]]\nname = "platfrom"\nsteps_per_degree = 1000.0\n')
    with pytest.raises(BRDFFormatError, match=r"axis entry 1 \('platfrom'\) is not one of the rig's axes"):
        Rig.from_file(path)
    path.write_text('[[axes]]\nname = "turntable"\nmax_speed = 30.0\n')
    rig = Rig.from_file(path)
    assert rig.axes[0].name == "turntable" and rig.axes[0].max_speed == 30.0
    assert rig.axes[1:] == Rig.default().axes[1:]
    assert Rig.from_dict(rig.to_dict()) == rig  # all four in position order, as plans store them
    path.write_text('[[axes]]\nname = "platform"\nmax_speed = 30.0\n[[axes]]\nname = "platform"\n')
    with pytest.raises(BRDFFormatError, match=r"axis entries 0 and 1 are both for axis 0 \('platform'\)"):
        Rig.from_file(path)
