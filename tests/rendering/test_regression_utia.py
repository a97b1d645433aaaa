"""The image-regression fixture in this project's own tests: the ``utia`` BSDF against built-ins.

The stored references in ``references/`` were rendered from Mitsuba's built-in BSDFs
(``--regen-references`` renders them again from ``reference_scene``); the candidate renders the
same scene with the ``utia`` plugin on a table of the same BRDF. A correct plugin converges to
the same image, so the per-pixel Welch test must pass.
"""

from __future__ import annotations

import numpy as np

from brdfval.data.table import BRDFTable
from brdfval.mitsuba_env import import_mitsuba

ALBEDO = (0.6, 0.4, 0.2)


def sphere_scene(mi, bsdf):
    T = mi.ScalarTransform4f
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 3},
        "sensor": {"type": "perspective", "fov": 35,
                   "to_world": T().look_at(origin=[0, 1, 4], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 32, "height": 32},
                   "sampler": {"type": "independent"}},
        "sphere": {"type": "sphere", "bsdf": bsdf},
        "floor": {"type": "rectangle", "bsdf": {"type": "diffuse"},
                  "to_world": T().translate([0, -1, 0]).rotate([1, 0, 0], -90).scale(3)},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": 0.5}},
        "sun": {"type": "directional", "direction": [0.5, -1, -0.5], "irradiance": 2.0},
    }


def test_utia_lambertian_sphere_matches_builtin_diffuse(image_regression):
    mi = import_mitsuba()
    import brdfval_mitsuba

    values = np.broadcast_to(np.array(ALBEDO).reshape(3, 1, 1, 1, 1) / np.pi, (3, 6, 48, 6, 48))
    table = BRDFTable(np.array(values), name="lambert")
    candidate = sphere_scene(mi, brdfval_mitsuba.utia_dict(table))
    builtin = sphere_scene(mi, {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(ALBEDO)}})
    outcome = image_regression.check_scene(candidate, name="utia_lambert_sphere", spp=16, renders=8,
                                           reference_scene=builtin)
    assert outcome.tests == 32 * 32 * 3
