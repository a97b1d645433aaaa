"""Raw 81x81 measurements: directions, generation, file round trips and refusal of bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFFormatError, BRDFValueError
from brdfval.preprocessing.raw import (
    N_RAW_DIRECTIONS,
    N_RAW_PAIRS,
    RAW_PHI_COUNTS,
    RawMeasurement,
    add_noise,
    raw_direction_index,
    raw_directions,
    raw_from_function,
    raw_from_material,
    raw_from_table,
    raw_pair_angles,
    read_raw,
    write_raw,
)


def _lobe(ti, pi, tv, pv):
    """A smooth reciprocal analytic BRDF with some azimuthal structure (radians in, RGB out)."""
    base = 0.2 + 0.1 * np.cos(pi - pv) * np.sin(ti) * np.sin(tv) + 0.05 * np.cos(2 * (pi + pv))
    return np.stack([base, 0.5 * base, 0.25 * base + 0.01], axis=-1)


@pytest.fixture
def raw() -> RawMeasurement:
    r = raw_from_function(_lobe, name="m900_test01", device="synthetic")
    exposure = np.linspace(0.001, 0.1, N_RAW_PAIRS).reshape(N_RAW_DIRECTIONS, N_RAW_DIRECTIONS)
    return RawMeasurement(r.rgb, name=r.name, metadata=r.metadata, sample_fields={"exposure": exposure})


def _arrays(path):
    with np.load(path, allow_pickle=False) as npz:
        return {k: npz[k] for k in npz.files}


def test_directions_follow_the_sampling():
    theta, phi = raw_directions()
    assert len(theta) == 81 and N_RAW_PAIRS == 6561
    for t, n in zip((0, 15, 30, 45, 60, 75), RAW_PHI_COUNTS, strict=True):
        ring = phi[theta == t]
        assert len(ring) == n
        np.testing.assert_allclose(ring, np.arange(n) * 360.0 / n)
    assert np.array_equal(raw_direction_index(theta, phi), np.arange(81))
    assert raw_direction_index(15.0, 360.0) == 1  # wraps
    assert raw_direction_index(15.0, 30.0) == -1  # not a direction of the 15-degree ring
    assert raw_direction_index(0.0, 123.0) == 0  # the normal has no azimuth


def test_generation_from_function_and_table_agree_at_grid_nodes():
    table = BRDFTable.from_function(_lobe)
    from_table = raw_from_table(table)
    from_fn = raw_from_function(_lobe)
    ti, pi, tv, pv = raw_pair_angles()
    # Raw directions on grid nodes (every ring but 45 and 60 degrees): the lookup is exact there.
    on_grid = np.isin(ti, (0, 15, 30, 75)) & np.isin(tv, (0, 15, 30, 75))
    np.testing.assert_allclose(from_table.rgb[on_grid], from_fn.rgb[on_grid], atol=1e-12)
    # Between nodes the lookup interpolates: close, not equal.
    off = ~on_grid
    assert np.abs(from_table.rgb[off] - from_fn.rgb[off]).max() > 1e-6
    assert np.abs(from_table.rgb[off] - from_fn.rgb[off]).max() < 0.01


def test_generation_from_the_database_model_is_exact():
    from brdfval.data.database import material_spec
    from brdfval.data.database.models import evaluate

    raw = raw_from_material("m076_fabric111", noise=0.0)
    spec = material_spec("m076_fabric111")
    ti, pi, tv, pv = (np.radians(a) for a in raw_pair_angles())
    np.testing.assert_allclose(raw.rgb, evaluate(spec.params, ti, pi, tv, pv, rotation_deg=spec.rotation_deg))
    assert raw.metadata["rotation_deg"] == spec.rotation_deg
    assert raw.metadata["category"] == "fabric"


def test_noise_is_seeded():
    raw = raw_from_function(_lobe)
    a = add_noise(raw, relative=0.02, seed=5)
    b = add_noise(raw, relative=0.02, seed=5)
    c = add_noise(raw, relative=0.02, seed=6)
    assert np.array_equal(a.rgb, b.rgb)
    assert not np.array_equal(a.rgb, c.rgb)
    rel = (a.rgb - raw.rgb) / raw.rgb
    assert 0.015 < rel.std() < 0.025
    assert a.metadata["noise_relative"] == 0.02
    with pytest.raises(BRDFValueError):
        add_noise(raw, relative=-1)


@pytest.mark.parametrize("ext", ["npz", "csv"])
def test_round_trip(tmp_path, raw, ext):
    path = write_raw(raw, tmp_path / f"m.{ext}")
    back = read_raw(path)
    np.testing.assert_array_equal(back.rgb, raw.rgb)
    np.testing.assert_array_equal(back.sample_fields["exposure"], raw.sample_fields["exposure"])
    assert back.name == "m900_test01"
    assert back.metadata == {"device": "synthetic"}
    assert [p.name for p in tmp_path.iterdir()] == [f"m.{ext}"]  # no temporary left behind


def test_samples_in_any_order(tmp_path, raw):
    path = write_raw(raw, tmp_path / "m.npz")
    arrays = _arrays(path)
    order = np.random.default_rng(0).permutation(N_RAW_PAIRS)
    for key in arrays:
        if key != "header":
            arrays[key] = arrays[key][order]
    np.savez(tmp_path / "shuffled.npz", **arrays)
    back = read_raw(tmp_path / "shuffled.npz")
    np.testing.assert_array_equal(back.rgb, raw.rgb)
    np.testing.assert_array_equal(back.sample_fields["exposure"], raw.sample_fields["exposure"])


def _rewrite(tmp_path, raw, name, change):
    arrays = _arrays(write_raw(raw, tmp_path / "good.npz"))
    change(arrays)
    np.savez(tmp_path / name, **arrays)
    return tmp_path / name


def test_missing_directions_are_named(tmp_path, raw):
    def drop(arrays):
        for key in arrays:
            if key != "header":
                arrays[key] = arrays[key][5:]

    path = _rewrite(tmp_path, raw, "missing.npz", drop)
    with pytest.raises(BRDFFormatError, match=r"missing 5 of the 6561 light/view pairs") as err:
        read_raw(path)
    assert str(path) in str(err.value)
    assert "first missing: light (theta, phi) = (0, 0) deg" in str(err.value)


def test_mismatched_sizes(tmp_path, raw):
    def shorten(arrays):
        arrays["rgb"] = arrays["rgb"][:-1]

    with pytest.raises(BRDFFormatError, match=r"mismatched sizes: .*rgb 6560"):
        read_raw(_rewrite(tmp_path, raw, "sizes.npz", shorten))


def test_nan_values(tmp_path, raw):
    def poison(arrays):
        arrays["rgb"][17, 1] = np.nan

    with pytest.raises(BRDFFormatError, match="1 NaN or infinite rgb values"):
        read_raw(_rewrite(tmp_path, raw, "nan.npz", poison))


def test_direction_not_of_the_sampling(tmp_path, raw):
    def move(arrays):
        arrays["phi_v_deg"][100] += 7.0

    with pytest.raises(BRDFFormatError, match="outside the 81-direction sampling; first: sample 100, view"):
        read_raw(_rewrite(tmp_path, raw, "moved.npz", move))


def test_repeated_pair(tmp_path, raw):
    def repeat(arrays):
        for key in ("theta_i_deg", "phi_i_deg", "theta_v_deg", "phi_v_deg"):
            arrays[key][1] = arrays[key][0]

    with pytest.raises(BRDFFormatError, match="appear more than once"):
        read_raw(_rewrite(tmp_path, raw, "repeat.npz", repeat))


def test_wrong_file_types(tmp_path, raw):
    text = tmp_path / "text.npz"
    text.write_text("theta,phi\n")
    with pytest.raises(BRDFFormatError, match="is not a numpy .npz archive"):
        read_raw(text)
    other = tmp_path / "other.npz"
    np.savez(other, values=np.zeros(3))
    with pytest.raises(BRDFFormatError, match=r"arrays \['header'"):
        read_raw(other)

    def foreign(arrays):
        arrays["header"] = np.array(json.dumps({"format": "something-else"}))

    with pytest.raises(BRDFFormatError, match="does not declare format 'brdfval-raw'"):
        read_raw(_rewrite(tmp_path, raw, "foreign.npz", foreign))
    with pytest.raises(BRDFFormatError, match="extension '.bin'"):
        read_raw(write_raw(raw, tmp_path / "x.npz").rename(tmp_path / "x.bin"))
    with pytest.raises(BRDFFormatError, match="does not exist"):
        read_raw(tmp_path / "absent.npz")
    with pytest.raises(BRDFFormatError, match="cannot be written"):
        write_raw(raw, tmp_path / "x.txt")


def test_bad_csv(tmp_path, raw):
    path = write_raw(raw, tmp_path / "m.csv")
    lines = path.read_text().splitlines()
    (tmp_path / "short.csv").write_text("\n".join(lines[:-3]) + "\n")
    with pytest.raises(BRDFFormatError, match="missing 3 of the 6561"):
        read_raw(tmp_path / "short.csv")
    (tmp_path / "cols.csv").write_text("a,b,c\n1,2,3\n")
    with pytest.raises(BRDFFormatError, match="first columns must be theta_i_deg"):
        read_raw(tmp_path / "cols.csv")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(BRDFFormatError, match="not a text"):
        read_raw(tmp_path / "bin.csv")


def test_measurement_validates_its_arrays():
    with pytest.raises(BRDFValueError, match="shape"):
        RawMeasurement(np.zeros((80, 81, 3)))
    bad = np.zeros((81, 81, 3))
    bad[3, 4, 1] = np.inf
    with pytest.raises(BRDFValueError, match="light 3, view 4, channel 1"):
        RawMeasurement(bad)
    with pytest.raises(BRDFValueError, match="per-sample field 'exposure'"):
        RawMeasurement(np.zeros((81, 81, 3)), sample_fields={"exposure": np.zeros(10)})


def test_from_samples_in_a_capture_layout():
    """The capture planner's 81 x 81 direction list (illumination fastest) is accepted as is."""
    from brdfval.capture.planner import bonn_directions

    dirs = bonn_directions()
    rgb = _lobe(*np.radians(dirs).T)
    raw = RawMeasurement.from_samples(dirs, rgb, name="captured", exposure=np.full(len(dirs), 0.02))
    np.testing.assert_allclose(raw.rgb, raw_from_function(_lobe).rgb)
    assert raw.name == "captured" and np.all(raw.sample_fields["exposure"] == 0.02)
    with pytest.raises(BRDFValueError, match="raw samples: missing 1 of the 6561"):
        RawMeasurement.from_samples(dirs[1:], rgb[1:])
    with pytest.raises(BRDFValueError, match=r"\(n, 4\) array"):
        RawMeasurement.from_samples(dirs[:, :3], rgb)


@pytest.mark.parametrize("ext", ["npz", "csv"])
def test_a_write_replaces_only_a_raw_file(tmp_path, raw, ext):
    """``brdfval raw synth --out classes.csv`` must not destroy a user's CSV (or zip): an existing
    file is replaced only when it is a raw measurement brdfval wrote (docs/reliability.md)."""
    import zipfile

    from brdfval.errors import BRDFPathError

    csv_file = tmp_path / "classes.csv"
    csv_file.write_text("name,category\nm001_paper01,paper\n")
    zip_file = tmp_path / "photos.npz"
    with zipfile.ZipFile(zip_file, "w") as z:
        z.writestr("a.txt", "hello")
    other_npz = tmp_path / "arrays.npz"
    np.savez(other_npz, rgb=np.zeros(3))  # a numpy archive, not a raw measurement
    foreign = {"csv": [csv_file], "npz": [zip_file, other_npz]}[ext]
    for path in foreign:
        before = path.read_bytes()
        with pytest.raises(BRDFPathError, match="exists and is not"):
            write_raw(raw, path)
        assert path.read_bytes() == before
    own = write_raw(raw, tmp_path / f"m.{ext}")
    write_raw(add_noise(raw, relative=0.01, seed=1), own)  # its own kind: replaced
    assert read_raw(own).metadata["noise_relative"] == 0.01
    empty = tmp_path / f"empty.{ext}"
    empty.write_bytes(b"")
    write_raw(raw, empty)  # an empty file holds nothing to lose
    assert read_raw(empty).name == raw.name


def test_a_csv_with_a_byte_order_mark_is_read(tmp_path, raw):
    """A raw CSV re-saved by a spreadsheet ("CSV UTF-8": a byte-order mark) was refused."""
    path = write_raw(raw, tmp_path / "m.csv")
    saved = tmp_path / "saved.csv"
    saved.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    back = read_raw(saved)
    np.testing.assert_array_equal(back.rgb, raw.rgb)
    assert back.name == raw.name
