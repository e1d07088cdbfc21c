"""Plots of the offline experiments (PNG, matplotlib's Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from models.registry import make_variant  # noqa: E402


def _label(variant: str) -> str:
    return make_variant(variant, 1, 2, 1).display_name or variant


def _axes(n: int):
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False, sharey=True)
    return fig, axes[0]


def plot_linearity(results: dict, out: str | Path) -> Path:
    """results: {task: {variant: linearity_curve(...)}} -> one panel per task."""
    fig, axes = _axes(len(results))
    for ax, (task, per_variant) in zip(axes, results.items()):
        for v, c in per_variant.items():
            ax.plot(c["stick_norms"], c["cosine_mean"], marker="o", ms=3, label=_label(v))
        ax.set(title=task, xlabel="stick norm ||s|| (1 = full deflection)", ylim=(None, 1.02))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("cosine(f, linearisation at a = 0)")
    axes[-1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return Path(out)


def plot_simteleop(results: dict, out: str | Path) -> Path:
    """results: {task: {variant: simteleop(...)}}; solid nonlinear, dashed linearised."""
    fig, axes = _axes(len(results))
    for ax, (task, per_variant) in zip(axes, results.items()):
        for i, (v, r) in enumerate(per_variant.items()):
            color = f"C{i}"
            ax.plot(r["stick_norms"], r["nonlinear"]["distance_mean"], "-o", ms=3, color=color, label=_label(v))
            ax.plot(r["stick_norms"], r["linearised"]["distance_mean"], "--", color=color)
        ax.set(title=task, xlabel="action (stick) norm", yscale="log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("final distance to target (state std units)")
    axes[-1].legend(fontsize=8, title="solid: map, dashed: linearised", title_fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return Path(out)
