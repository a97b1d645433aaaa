import numpy as np
import pytest

from brdfval.data.formats import read_brdf, write_brdf
from brdfval.data.formats.utia_bin import BIN_SIZE
from brdfval.data.formats.utia_exr import read_exr_image, write_exr_image
from brdfval.errors import BRDFFormatError


def test_bin_is_byte_exact_to_spec(tmp_path, random_table):
    path = write_brdf(random_table, tmp_path / "m999_random01.bin")
    data = path.read_bytes()
    assert len(data) == BIN_SIZE == 1_990_656
    flat = np.frombuffer(data, dtype="<f8")
    c, ti, pi, tv, pv = 2, 3, 17, 5, 40
    assert flat[c * 82944 + 288 * (48 * ti + pi) + 48 * tv + pv] == random_table.values[c, ti, pi, tv, pv]
    back = read_brdf(path)
    np.testing.assert_array_equal(back.values, random_table.values)
    assert back.name == "m999_random01"


@pytest.mark.parametrize("pixel_type, tol", [("float", 1e-6), ("half", 1e-3)])
def test_exr_round_trip_and_orientation(tmp_path, random_table, pixel_type, tol):
    path = write_brdf(random_table, tmp_path / "t.exr", pixel_type=pixel_type)
    image, header = read_exr_image(path)
    assert image.shape == (288, 288, 3)
    # row 0 is the first scanline; row = 48*ti + pi, column = 48*tv + pv
    np.testing.assert_allclose(image[48 * 1 + 2, 48 * 3 + 4], random_table.values[:, 1, 2, 3, 4], rtol=tol)
    back = read_brdf(path)
    np.testing.assert_allclose(back.values, random_table.values, rtol=tol)
    assert back.name == random_table.name and back.metadata["category"] == "others"


def test_writes_are_atomic(tmp_path, random_table, monkeypatch):
    target = tmp_path / "keep.bin"
    write_brdf(random_table, target)
    before = target.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr("os.replace", boom)
    with pytest.raises(OSError, match="disk full"):
        write_brdf(random_table.scaled(2.0), target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.bin"]


def test_bad_inputs_have_clear_errors(tmp_path, random_table):
    good = write_brdf(random_table, tmp_path / "good.bin").read_bytes()
    cases = {}
    (tmp_path / "short.bin").write_bytes(good[:-8])
    cases["short.bin"] = "truncated"
    (tmp_path / "long.bin").write_bytes(good + b"\0" * 8)
    cases["long.bin"] = "too long"
    nan = bytearray(good)
    nan[8 * 100:8 * 101] = np.array([np.nan]).tobytes()
    (tmp_path / "nan.bin").write_bytes(bytes(nan))
    cases["nan.bin"] = "NaN or infinite"
    write_exr_image(np.ones((4, 4, 3)), tmp_path / "exr_named.bin")
    cases["exr_named.bin"] = "OpenEXR file, not a UTIA .bin"
    (tmp_path / "text.exr").write_text("hello")
    cases["text.exr"] = "expected OpenEXR"
    write_exr_image(np.ones((10, 288, 3)), tmp_path / "small.exr")
    cases["small.exr"] = "288x10 pixels"
    (tmp_path / "x.png").write_bytes(b"")
    cases["x.png"] = "unknown extension"
    cases["missing.bin"] = "does not exist"
    inf_img = np.ones((288, 288, 3))
    inf_img[5, 6, 0] = np.inf
    import OpenEXR  # written past brdfval's writer, which refuses infinite values

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": inf_img.astype(np.float32)}) as exr:
        exr.write(str(tmp_path / "inf.exr"))
    cases["inf.exr"] = "row 5, column 6"
    for name, message in cases.items():
        with pytest.raises(BRDFFormatError, match=message) as info:
            read_brdf(tmp_path / name)
        assert name in str(info.value)


def test_exr_with_wrong_channels_is_refused(tmp_path):
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"Y": np.ones((288, 288), np.float32)}) as f:
        f.write(str(tmp_path / "gray.exr"))
    with pytest.raises(BRDFFormatError, match="missing R, G, B"):
        read_brdf(tmp_path / "gray.exr")


def test_clamp_on_request(tmp_path, random_table):
    v = random_table.values.copy()
    v[0, 0, 0, 1, 1] = -0.25
    write_brdf(random_table.replace(v), tmp_path / "neg.bin")
    assert read_brdf(tmp_path / "neg.bin").negative_count == 1
    clamped = read_brdf(tmp_path / "neg.bin", clamp_negatives=True)
    assert clamped.negative_count == 0 and clamped.metadata["clamped_negatives"] == 1


def test_atomic_writes_get_ordinary_permissions(tmp_path, random_table):
    import os

    umask = os.umask(0o022)
    try:
        path = write_brdf(random_table, tmp_path / "perm.bin")
    finally:
        os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o644


def test_a_bin_write_replaces_a_table_not_a_text_file(tmp_path, random_table):
    """``brdfval convert a.exr notes.bin`` replaced a text file: a .bin has no magic number, and
    any file up to the table's size counted as a (cut-short) table."""
    from brdfval.errors import BRDFPathError

    notes = tmp_path / "notes.bin"
    notes.write_text("measurement log, 2026-12-24\nspecimen 3 rotated by 30 degrees\n")
    before = notes.read_bytes()
    with pytest.raises(BRDFPathError, match=r"notes\.bin: exists and is not a UTIA \.bin table"):
        write_brdf(random_table, notes)
    assert notes.read_bytes() == before
    # still replaced: a table, whole or cut short (a damaged copy is rebuilt), of any values
    # (a whole table whose first bytes happen to be printable: 0.25 repeated is b"\0..\xd0?")
    cut = tmp_path / "cut.bin"
    write_brdf(random_table, cut)
    cut.write_bytes(cut.read_bytes()[:1000])
    write_brdf(random_table, cut)
    assert np.array_equal(read_brdf(cut).values, random_table.values)
    printable = np.frombuffer(b"ABCDEFG?" * 248_832, dtype="<f8").reshape(3, 6, 48, 6, 48)
    whole = tmp_path / "printable.bin"
    whole.write_bytes(printable.tobytes())  # a whole-size table whose bytes are all text
    write_brdf(random_table, whole)
    assert np.array_equal(read_brdf(whole).values, random_table.values)
