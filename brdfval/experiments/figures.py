"""Figures 6 and 7 of Filip & Vavra 2014 from an experiment's results (matplotlib, PNG and SVG).

* ``fig6_<count>.png/.svg``: PSNR of every material at one sample count, materials sorted by the
  PSNR of *adaptive* (Figure 6); one line per method, the material's category shown as coloured
  marks along the bottom.
* ``fig7.png/.svg``: (a) mean PSNR and (b) instability IS versus sample count (Figure 7).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from brdfval.data.formats._atomic import atomic_path
from brdfval.sampling import METHODS, reference_method

__all__ = ["write_figures", "method_style"]


def method_style(method: str) -> dict[str, Any]:
    """Matplotlib style of a method's line: the registry's (the paper's legend colours: adaptive
    blue, uniform green, global brown, lin.comb. magenta, slices black, proposed1 red, proposed2
    cyan; a grey dashed oracle)."""
    entry = METHODS.get(method)
    return dict(entry.style) if entry is not None else {}


def _save(fig, out: Path, stem: str) -> None:
    for ext in ("png", "svg"):
        with atomic_path(out / f"{stem}.{ext}") as tmp:
            fig.savefig(tmp, format=ext, dpi=130, bbox_inches="tight")


def write_figures(results_dir: str | Path, rows: list[dict[str, Any]], summary: dict[str, Any]) -> list[Path]:
    """Write Figure 6 (every count) and Figure 7 under ``results_dir/figures``; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    reference = reference_method()
    out = Path(results_dir) / "figures"
    out.mkdir(parents=True, exist_ok=True)
    methods, counts = list(summary["methods"]), sorted(int(c) for c in summary["counts"])
    ok = [r for r in rows if r["status"] == "ok" and math.isfinite(float(r["psnr"]))]
    psnr = {(r["method"], int(r["count"]), r["material"]): float(r["psnr"]) for r in ok}
    category = {r["material"]: r["category"] for r in rows}
    cats = sorted(set(category.values()))
    cmap = plt.get_cmap("tab10")
    cat_colour = {c: cmap(k % 10) for k, c in enumerate(cats)}
    written = []
    for c in counts:
        mats = sorted({m for (_, cc, m) in psnr if cc == c})
        if not mats:
            continue
        ref = reference if any((reference, c, m) in psnr for m in mats) else methods[0]
        mats.sort(key=lambda m: psnr.get((ref, c, m), -np.inf))
        x = np.arange(len(mats))
        fig, ax = plt.subplots(figsize=(max(6.0, 0.09 * len(mats) + 4), 4.2))
        for meth in methods:
            y = np.array([psnr.get((meth, c, m), np.nan) for m in mats])
            if np.isfinite(y).any():
                mean = np.nanmean(y)
                ax.plot(x, y, marker=".", ms=3, label=f"{meth} ({mean:.1f} dB)",
                        **method_style(meth))
        lo = ax.get_ylim()[0]
        for k, m in enumerate(mats):
            ax.plot([k], [lo], marker="s", ms=5, color=cat_colour[category.get(m, "?")], clip_on=False)
        for cat in cats:
            ax.plot([], [], marker="s", ls="", color=cat_colour[cat], label=f"[{cat}]")
        ax.set_xlabel(f"material (sorted by {ref} PSNR)")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # material ranks: no 0.5 with few of them
        ax.set_ylabel("PSNR [dB]")
        ax.set_title(f"Figure 6 analogue: {c} samples, {len(mats)} materials")
        ax.legend(fontsize=7, ncol=2, loc="best")
        ax.grid(alpha=0.3)
        _save(fig, out, f"fig6_{c}")
        plt.close(fig)
        written += [out / f"fig6_{c}.png", out / f"fig6_{c}.svg"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for meth in methods:
        ys = [summary["mean_psnr"].get(meth, {}).get(str(c)) for c in counts]
        iss = [summary["instability"].get(meth, {}).get(str(c)) for c in counts]
        style = method_style(meth)
        a.plot(counts, [np.nan if v is None else v for v in ys], marker="o", label=meth, **style)
        if meth != reference:
            b.plot(counts, [np.nan if v is None else v for v in iss], marker="o", label=meth, **style)
    a.set_xlabel("samples")
    a.set_ylabel("mean PSNR [dB]")
    a.set_title("(a) reconstruction PSNR")
    b.set_xlabel("samples")
    b.set_ylabel("IS [dB]")
    b.set_title("(b) instability IS")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # a run with no result has no line (and no legend)
            ax.legend(fontsize=7)
    _save(fig, out, "fig7")
    plt.close(fig)
    return written + [out / "fig7.png", out / "fig7.svg"]
