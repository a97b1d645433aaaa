"""``brdfval info`` and ``brdfval convert`` on MERL ``.binary`` and RGL-EPFL ``.bsdf`` files."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from brdfval.cli import main
from brdfval.data.formats import read_brdf
from brdfval.data.formats.merl import MERL_SHAPE, merl_sample_angles, read_merl, write_merl


def _merl_file(path):
    th, td, _ = merl_sample_angles()
    lobe = 0.1 + np.exp(-((th[:, None] / 0.2) ** 2)) * np.cos(td[None, :]) ** 2
    values = np.broadcast_to(lobe[None, :, :, None] * np.array([1.0, 0.8, 0.5])[:, None, None, None],
                             MERL_SHAPE)
    return write_merl(values, path)


def test_info_and_convert_merl(tmp_path, capsys):
    src = _merl_file(tmp_path / "gloss.binary")
    assert main(["info", str(src), "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["name"] == "gloss" and facts["shape"] == [3, 6, 48, 6, 48]
    assert facts["metadata"]["format"] == "MERL" and facts["reciprocity_error"] < 1e-9
    out = tmp_path / "gloss.exr"
    assert main(["convert", str(src), str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    np.testing.assert_allclose(read_brdf(out).values, read_merl(src).values, rtol=1e-6)


def test_info_and_convert_rgl(tmp_path, rgl_dir, capsys):
    src = rgl_dir / "acrylic_felt_green_rgb.bsdf"
    # `info` as a user runs it: a fresh process through the module entry point
    run = subprocess.run([sys.executable, "-m", "brdfval", "info", str(src)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "acrylic_felt_green_rgb" in run.stdout and "Green acrylic felt" in run.stdout
    out = tmp_path / "felt.bin"
    assert main(["convert", str(src), str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    table = read_brdf(out)
    r, g, b = table.values.reshape(3, -1).mean(axis=1)
    assert g > r > b > 0


def test_bad_file_is_one_clear_cli_error(tmp_path, capsys):
    bad = tmp_path / "broken.bsdf"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 32)
    assert main(["info", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "brdfval info: error:" in err and "broken.bsdf" in err and "PNG" in err
    short = tmp_path / "short.binary"
    short.write_bytes(_merl_file(tmp_path / "ok.binary").read_bytes()[:1000])
    assert main(["convert", str(short), str(tmp_path / "x.bin")]) == 1
    assert "short.binary: truncated" in capsys.readouterr().err
    assert not (tmp_path / "x.bin").exists()
