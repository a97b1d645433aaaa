"""Real measured RGL-EPFL materials rendered through the ``utia`` plugin versus Mitsuba's ``measured``.

Each ``.bsdf`` file is read onto the UTIA grid by `brdfval.data.formats.rgl.read_rgl` (which
evaluates Mitsuba's ``measured`` BSDF at the nodes) and rendered on the same sphere with the
same seed as the built-in ``measured`` BSDF. Measured (32x32, shared 2-core machine): relative
L1 0.011 to 0.025 under a directional light (noise-free comparison) and 0.005 to 0.008 in a
path-traced environment at 128 spp; the error is the 15/7.5 degree tabulation of the measured
lobes (largest for the felt's grazing sheen). Bounds: 0.04 and 0.015.
"""

from __future__ import annotations

import pytest


def test_rgl_materials_render_close_to_measured(mi, rgl_dir, render_sphere, rel_l1):
    import brdfval_mitsuba as bm

    from brdfval.data.formats.rgl import read_rgl

    files = sorted(rgl_dir.glob("*.bsdf"))
    assert files
    for path in files:
        table = read_rgl(path, progress=False)
        reference_entry = {"type": "measured", "filename": str(path)}
        direct = rel_l1(render_sphere(reference_entry), render_sphere(bm.utia_dict(table)))
        assert direct < 0.04, f"{path.name}: relative L1 {direct:.4f} (directional light)"
        reference = render_sphere(reference_entry, environment=True, spp=128)
        image = render_sphere(bm.utia_dict(table), environment=True, spp=128)
        env = rel_l1(reference, image)
        assert env < 0.015, f"{path.name}: relative L1 {env:.4f} (environment)"
        assert image.mean() == pytest.approx(reference.mean(), rel=0.01)
