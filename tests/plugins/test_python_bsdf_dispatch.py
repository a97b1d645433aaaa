"""What Mitsuba's path integrator calls on a Python BSDF: the premise of the plugin's speed figures.

The ``utia`` plugin pays two table lookups per path vertex because the integrator calls
``eval_pdf`` (toward the emitter) and ``sample`` (the next direction) separately; Mitsuba's
fused ``eval_pdf_sample`` is not dispatched to Python (benchmarks/RESULTS.md, "Mitsuba plugin").
If a Mitsuba release starts calling a Python ``eval_pdf_sample``, this test fails: the plugin
can then share one incident position and one lookup between the two.
"""

from __future__ import annotations


def test_path_integrator_calls_eval_pdf_and_sample_not_the_fused_method(mi):
    import drjit as dr

    calls: dict[str, int] = {}

    def count(name: str) -> None:
        calls[name] = calls.get(name, 0) + 1

    class Counting(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.m_components = [mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide]
            self.m_flags = self.m_components[0]

        def sample(self, ctx, si, sample1, sample2, active=True):
            count("sample")
            bs = dr.zeros(mi.BSDFSample3f)
            bs.wo = mi.warp.square_to_cosine_hemisphere(sample2)
            bs.pdf = mi.warp.square_to_cosine_hemisphere_pdf(bs.wo)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
            bs.sampled_component = mi.UInt32(0)
            return bs, mi.Color3f(0.5)

        def eval(self, ctx, si, wo, active=True):
            count("eval")
            return mi.Color3f(0.5 * dr.inv_pi * dr.maximum(wo.z, 0.0))

        def pdf(self, ctx, si, wo, active=True):
            count("pdf")
            return mi.warp.square_to_cosine_hemisphere_pdf(wo)

        def eval_pdf(self, ctx, si, wo, active=True):
            count("eval_pdf")
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def eval_pdf_sample(self, ctx, si, wo, sample1, sample2, active=True):
            count("eval_pdf_sample")
            value, pdf = self.eval_pdf(ctx, si, wo, active)
            return (value, pdf, *self.sample(ctx, si, sample1, sample2, active))

        def to_string(self):
            return "Counting"

    mi.register_bsdf("brdfval_counting", lambda props: Counting(props))
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "path", "max_depth": 3},
        "shape": {"type": "sphere", "bsdf": {"type": "brdfval_counting"}},
        "light": {"type": "constant"},
        "sensor": {"type": "perspective",
                   "to_world": mi.ScalarTransform4f().look_at([0, 0, 4], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 8, "height": 8}},
    })
    dr.eval(mi.render(scene, spp=2))
    assert calls.get("eval_pdf", 0) > 0 and calls.get("sample", 0) > 0, calls
    assert "eval_pdf_sample" not in calls, (
        f"Mitsuba {mi.__version__} calls a Python BSDF's eval_pdf_sample ({calls}): the utia plugin "
        "can now fuse its two lookups per vertex (see benchmarks/RESULTS.md)"
    )
