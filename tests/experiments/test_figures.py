"""Figures 6 and 7 of the experiment (`brdfval.experiments.figures`)."""

from __future__ import annotations

import numpy as np

from brdfval.experiments import figures


def test_figure_6_ticks_are_material_ranks(tmp_path, monkeypatch):
    """With few materials matplotlib's default ticks fell between them (0.5, 1.5): the x axis of
    Figure 6 is the rank of a material, so its ticks are whole numbers."""
    saved = {}

    def keep(fig, out, stem):
        saved[stem] = [tick for ax in fig.axes for tick in ax.get_xticks()
                       if ax.get_xlim()[0] <= tick <= ax.get_xlim()[1]]

    monkeypatch.setattr(figures, "_save", keep)
    rows = [{"method": m, "count": 297, "material": f"m00{k}_paper0{k}", "category": "paper",
             "status": "ok", "psnr": 40.0 + k + (m == "uniform")}
            for k in (1, 2) for m in ("adaptive", "uniform")]
    summary = {"methods": ["adaptive", "uniform"], "counts": [297],
               "mean_psnr": {"adaptive": {"297": 41.5}, "uniform": {"297": 42.5}},
               "instability": {"uniform": {"297": 1.0}}}
    figures.write_figures(tmp_path, rows, summary)
    ticks = np.array(saved["fig6_297"])
    assert len(ticks) >= 2 and np.all(ticks == np.round(ticks)), ticks
