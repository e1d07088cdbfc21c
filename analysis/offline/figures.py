"""Plots of the offline experiments (PNG, matplotlib's Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from models.registry import make_variant  # noqa: E402

VARIANTS = ("scl", "ae", "ae_loss", "noah", "noah_loss")  # the order of their colours, C0 to C4


def _label(variant: str) -> str:
    return make_variant(variant, 1, 2, 1).display_name or variant


def _axes(n: int):
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False, sharey=True)
    return fig, axes[0]


def plot_linearity(results: dict, out: str | Path, study_maps: dict | None = None) -> Path:
    """results: {task: {variant: curve}}, each curve from :func:`models.evaluation.linearity.linearity_curve`
    or :func:`~models.evaluation.linearity.across_seeds` (then a band of ± one std over seeds);
    one panel per task, and one of ``study_maps`` ({folder: curve}) when given. On the latent
    axis (log scale), a curve's data latents are marked: median (v) and 95th percentile (^)."""
    panels = {**results, **({"study maps": study_maps} if study_maps else {})}
    fig, axes = _axes(len(panels))
    for ax, (task, per_variant) in zip(axes, panels.items()):
        latent, drawn = False, list[str]()
        for i, (v, c) in enumerate(per_variant.items()):
            latent = "latent_norms" in c
            x = np.asarray(c["latent_norms"] if latent else c["stick_norms"])
            y = np.asarray(c["cosine_mean"])
            variant = c.get("variant", v)  # a study map's key is its folder
            color = f"C{VARIANTS.index(variant)}" if variant in VARIANTS else f"C{i}"  # one colour per variant
            style = ("-", "--", ":", "-.")[drawn.count(variant) % 4]  # two maps of one variant
            drawn.append(variant)
            label = f"{_label(variant)}: {v}" if "variant" in c else _label(v)
            ax.plot(x, y, style, marker="o", ms=3, color=color, label=label)
            spread = c.get("cosine_std_over_seeds")
            if spread is not None and c.get("seeds", 1) > 1:
                ax.fill_between(x, y - np.asarray(spread), y + np.asarray(spread), color=color, alpha=0.15, lw=0)
            for q, marker in (("median", "v"), ("p95", "^")):
                at = (c.get("data_latents") or {}).get(q)
                if latent and at is not None and x[0] <= at <= x[-1]:
                    ax.plot([at], [np.interp(at, x, y)], marker, ms=8, color=color, mec="k", mew=0.6)
        ax.set(title=task,
               xlabel="latent action norm ||a||" if latent else "stick norm ||s|| (1 = full deflection)")
        if latent:
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
    lowest = min(min(c["cosine_mean"]) for per in panels.values() for c in per.values())
    axes[0].set_ylim(min(lowest - 0.05 * (1.0 - lowest), 0.99), 1.0 + 0.05 * max(1.0 - lowest, 0.01))  # shared
    axes[0].set_ylabel("cosine(f, linearisation at a = 0)")
    for ax in axes:
        ax.legend(fontsize=7)
    axes[0].get_legend().set_title("v median, ^ 95th pct of the data latents;\nband ± std over seeds",
                                   prop={"size": 6})
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return Path(out)


def plot_simteleop(results: dict, out: str | Path) -> Path:
    """results: {task: {variant: simteleop(...)}}; solid nonlinear, dashed linearised."""
    fig, axes = _axes(len(results))
    for ax, (task, per_variant) in zip(axes, results.items()):
        for i, (v, r) in enumerate(per_variant.items()):
            color = f"C{VARIANTS.index(v)}" if v in VARIANTS else f"C{i}"  # one colour per variant
            ax.plot(r["stick_norms"], r["nonlinear"]["distance_mean"], "-o", ms=3, color=color, label=_label(v))
            ax.plot(r["stick_norms"], r["linearised"]["distance_mean"], "--", color=color)
            best = r["nonlinear"].get("best")
            if best is not None:  # the map at its best norm (the paper's Fig. 5(a))
                ax.plot([best["stick_norm"]], [best["distance_mean"]], "*", ms=11, color=color, mec="k", mew=0.5)
        ax.set(title=task, xlabel="action (stick) norm", yscale="log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("final distance to target (training units of x)")
    fullest = max(axes[:len(results)], key=lambda ax: len(ax.get_legend_handles_labels()[1]))  # a joined grid
    fullest.legend(fontsize=8, title="solid: map, dashed: linearised, star: best norm", title_fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return Path(out)


def plot_regression(table: dict, out: str | Path) -> Path:
    """Table I as a figure: per task, each variant's log10 test MSE per seed (small dots)
    and its mean ± std (large marker, error bar); filled: the best or not significantly
    worse (Tukey HSD), hollow: significantly worse. table: :func:`analysis.offline.regression.regression_table`."""
    tasks = list(table)
    variants = list(dict.fromkeys(v for row in table.values() for v in row))  # a joined grid may lack cells
    step = 0.8 / len(variants)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(tasks) + 2.0), 4.0))
    def color_of(i: int, v: str) -> str:
        return f"C{VARIANTS.index(v)}" if v in VARIANTS else f"C{i}"

    for i, v in enumerate(variants):
        color = color_of(i, v)
        for t, task in enumerate(tasks):
            if v not in table[task]:
                continue
            cell = table[task][v]
            x = t - 0.4 + step * (i + 0.5)
            worse = cell["significant_vs_best"] is True
            ax.errorbar(x, cell["log10_mse_mean"], yerr=cell["log10_mse_std"], fmt="o", ms=7, capsize=3,
                        color=color, mfc="white" if worse else color, mew=1.5)
            seeds = cell["log10_mse_per_seed"]
            ax.plot([x + step * 0.3] * len(seeds), seeds, ".", ms=3, color=color, alpha=0.7)
    ax.set_xticks(range(len(tasks)), tasks, rotation=15)
    for t in range(1, len(tasks)):
        ax.axvline(t - 0.5, color="0.85", lw=0.8)
    ax.set_ylabel("log10 test MSE (lower is better)")
    ax.set_title("mean ± std over seeds, dots: seeds; hollow: significantly worse than the task's best "
                 "(Tukey HSD, p < 0.05)", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    handles = [Line2D([], [], marker="o", ls="", ms=7, color=color_of(i, v), label=_label(v))
               for i, v in enumerate(variants)]
    ax.legend(handles=handles, fontsize=8, ncol=len(variants), loc="lower center", bbox_to_anchor=(0.5, 1.07),
              frameon=False)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return Path(out)
