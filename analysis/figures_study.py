"""The study's figures: NASA-TLX violins (the paper's Fig. 6), Likert distributions with the
significant pairs marked (Fig. 7), success rates (Fig. 8) and end-effector paths.

Figures are built with matplotlib's object API (no pyplot state), so a server
can make them in any thread; :func:`figure_png` turns one into PNG bytes.
Significance brackets show the pairs of one test family: ``paper`` (Dunn after
Kruskal-Wallis, as the paper) or ``within`` (the paired post-hoc tests).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from analysis.errors import OutputError
from analysis.labels import condition_label
from analysis.measures import TLX, likert_measure
from analysis.stats import TestResult
from analysis.study import StudyAnalysis
from analysis.success import success_frame
from analysis.tables import StudyTables
from analysis.trajectories import collect_paths
from study_protocol import LIKERT, OUTCOMES, SUBTASKS

_OUTCOME_LABELS = {"full": "full success", "no_pour": "all but the pour", "partial": "partial",
                   "none": "none"}
_FAMILY_LABELS = {"paper": "Dunn's test after Kruskal-Wallis", "within": "paired post-hoc tests "
                                                                         "after Friedman"}


def _colours(conditions: list[str]) -> dict[str, str]:
    return {c: f"C{i % 10}" for i, c in enumerate(conditions)}


def _stars(p: float) -> str:
    return "***" if p < 0.001 else "**" if p < 0.01 else "*"


def _brackets(ax: Axes, conditions: list[str], test: TestResult | None, top: float,
              step: float) -> float:
    """Draw a bracket over each significant pair of ``test``; returns the new top."""
    if test is None:
        return top
    x = {c: i for i, c in enumerate(conditions)}
    level = top
    for pair in sorted(test.pairs, key=lambda p: abs(x.get(p.a, 0) - x.get(p.b, 0))):
        if pair.p_value is None or pair.p_value >= test.alpha or pair.a not in x or pair.b not in x:
            continue
        level += step
        a, b = sorted((x[pair.a], x[pair.b]))
        ax.plot([a, a, b, b], [level - step * 0.3, level, level, level - step * 0.3], lw=0.8,
                color="0.2")
        ax.text((a + b) / 2, level, _stars(pair.p_value), ha="center", va="bottom", fontsize=8)
    return level + step


def _ratings(analysis: StudyAnalysis) -> pd.DataFrame:
    """The long ratings of ``analysis``, which :func:`analysis.study.analyse` always sets."""
    if analysis.ratings is None:
        raise TypeError("the figures need the ratings of analysis.study.analyse(), not None")
    return analysis.ratings


def tlx_violin(analysis: StudyAnalysis, family: str = "paper") -> Figure:
    """Raw NASA-TLX per mapping as violins with each participant's score (Fig. 6)."""
    conditions = analysis.conditions
    ratings = _ratings(analysis)
    scores = ratings[ratings["measure"] == TLX]
    fig = Figure(figsize=(1.4 * len(conditions) + 2.0, 3.8))
    ax = fig.subplots()
    colours = _colours(conditions)
    rng = np.random.default_rng(0)
    for i, c in enumerate(conditions):
        v = scores.loc[scores["condition"] == c, "value"].to_numpy(dtype=float)
        if v.size > 1 and np.ptp(v) > 0:
            body = ax.violinplot([v], positions=[i], showmedians=True, widths=0.8)
            # matplotlib types the values of violinplot's dict as Collection, but "bodies" is a list of them
            for part in body["bodies"]:  # type: ignore[attr-defined]
                part.set_facecolor(colours[c])
                part.set_alpha(0.35)
        if v.size:
            ax.scatter(i + rng.uniform(-0.08, 0.08, v.size), v, s=9, color=colours[c], zorder=3)
    ax.set_xticks(range(len(conditions)), [condition_label(c) for c in conditions])
    ax.set_ylabel("raw NASA-TLX (0-100, lower is better)")
    _brackets(ax, conditions, analysis.test(family, TLX), 100.0, 6.0)
    ax.set_ylim(-5, None)
    ax.set_title(f"Workload per mapping ({_FAMILY_LABELS.get(family, family)}: "
                 f"* p < {analysis.config.alpha:g})", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def likert_distributions(analysis: StudyAnalysis, family: str = "paper") -> Figure:
    """Per Likert item, how many participants gave each rating to each mapping (bubble area),
    the median (bar) and the significant pairs (Fig. 7)."""
    conditions = analysis.conditions
    ratings = _ratings(analysis)
    items = [i for i in LIKERT.item_ids if likert_measure(i) in set(ratings["measure"])]
    fig = Figure(figsize=(3.0 * max(1, len(items)), 3.8))
    axes = np.atleast_1d(fig.subplots(1, max(1, len(items)), sharey=True))
    colours = _colours(conditions)
    for ax, item in zip(axes, items):
        rows = ratings[ratings["measure"] == likert_measure(item)]
        for i, c in enumerate(conditions):
            v = rows.loc[rows["condition"] == c, "value"].to_numpy(dtype=float)
            if not v.size:
                continue
            levels, counts = np.unique(v, return_counts=True)
            ax.scatter(np.full(levels.size, i), levels, s=28 * counts, color=colours[c], alpha=0.6)
            ax.plot([i - 0.3, i + 0.3], [np.median(v)] * 2, color="0.1", lw=1.5)
        _brackets(ax, conditions, analysis.test(family, likert_measure(item)), 7.3, 0.55)
        ax.set_xticks(range(len(conditions)), [condition_label(c) for c in conditions],
                      rotation=35, ha="right", fontsize=8)
        ax.set_title(item, fontsize=10)
        ax.set_yticks(range(1, 8))
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("rating (7 = strongly agree)")
    fig.suptitle(f"Likert ratings (bubble area: participants; bar: median; "
                 f"{_FAMILY_LABELS.get(family, family)})", fontsize=9)
    fig.tight_layout()
    return fig


def success_bars(analysis: StudyAnalysis, kind: str = "test") -> Figure:
    """Rates of each outcome category and each subtask per mapping, with the Bernoulli
    standard deviation as error bars (Fig. 8)."""
    frame = success_frame(analysis.success, kind)
    conditions = analysis.conditions
    fig = Figure(figsize=(10.0, 3.8))
    axes = fig.subplots(1, 2)
    colours = _colours(conditions)
    for ax, (group, names, labels) in zip(axes, (
            ("categories", OUTCOMES, [_OUTCOME_LABELS[o] for o in OUTCOMES]),
            ("subtasks", SUBTASKS, list(SUBTASKS)))):
        width = 0.8 / max(1, len(conditions))
        for j, c in enumerate(conditions):
            rows = frame[(frame["condition"] == c) & (frame["group"] == group)].set_index("name")
            rates = [rows.loc[n, "rate"] if n in rows.index and rows.loc[n, "rate"] is not None
                     else 0.0 for n in names]
            stds = [rows.loc[n, "std"] if n in rows.index and rows.loc[n, "std"] is not None
                    else 0.0 for n in names]
            x = np.arange(len(names)) + (j - (len(conditions) - 1) / 2) * width
            rates_, stds_ = np.asarray(rates, dtype=float), np.asarray(stds, dtype=float)
            error = np.vstack([np.minimum(stds_, rates_), np.minimum(stds_, 1.0 - rates_)])
            ax.bar(x, rates_, width, yerr=error, color=colours[c], capsize=2,
                   label=condition_label(c), error_kw={"lw": 0.8})
        ax.set_xticks(range(len(names)), labels)
        ax.set_ylim(0, 1.02)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel(f"share of {kind} trials")
    axes[0].set_title("Outcome per trial", fontsize=10)
    axes[1].set_title("Subtasks achieved", fontsize=10)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=max(1, len(conditions)), fontsize=8,
               frameon=False)
    fig.suptitle("error bars: Bernoulli standard deviation sqrt(p (1 - p)), clipped to 0-1",
                 fontsize=8, y=0.02, va="bottom")
    fig.tight_layout(rect=(0, 0.05, 1, 0.92))
    return fig


def trajectory_plot(paths: dict[str, list[np.ndarray]], conditions: list[str]) -> Figure:
    """Top-down (x-y) end-effector paths of the test trials, one panel per mapping."""
    shown = [c for c in conditions if paths.get(c)]
    fig = Figure(figsize=(2.6 * max(1, len(shown)) + 0.6, 4.0))
    axes = np.atleast_1d(fig.subplots(1, max(1, len(shown)), sharex=True, sharey=True))
    colours = _colours(conditions)
    for ax, c in zip(axes, shown):
        for path in paths[c]:
            ax.plot(path[:, 0], path[:, 1], lw=0.7, alpha=0.5, color=colours[c])
            ax.plot(path[:1, 0], path[:1, 1], "o", ms=2.5, color="0.2")
        ax.set_title(f"{condition_label(c)} ({len(paths[c])} trials)", fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_aspect("equal", adjustable="box")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("y [m]")
    fig.suptitle("End-effector paths seen from above (test trials; dot: start)", fontsize=9)
    fig.tight_layout()
    return fig


def trial_paths(analysis: StudyAnalysis, tables: StudyTables, every: int = 10
                     ) -> dict[str, list[np.ndarray]]:
    """condition -> downsampled (n, 3) end-effector paths of its analysed test trials."""
    if tables.samples is None or analysis.trials is None:
        return {}
    test = analysis.trials[analysis.trials["trial_kind"] == "test"]
    keys = {(p, c, int(t), int(a)) for p, c, t, a in
            zip(test["participant_id"], test["condition"], test["trial_index"], test["attempt"])}
    paths = collect_paths(tables.samples, keys, every=every)
    out: dict[str, list[np.ndarray]] = {}
    for key in sorted(paths):
        out.setdefault(key[1], []).append(paths[key])
    return out


def study_figures(analysis: StudyAnalysis, tables: StudyTables | None = None, *,
                  family: str = "paper", every: int = 10) -> dict[str, Figure]:
    """Every figure of the report: ``tlx_violin``, ``likert``, ``success`` and, when the
    samples can be read, ``trajectories``."""
    figures: dict[str, Figure] = {}
    ratings = _ratings(analysis)
    if (ratings["measure"] == TLX).any():
        figures["tlx_violin"] = tlx_violin(analysis, family)
    if ratings["measure"].str.startswith("likert.").any():
        figures["likert"] = likert_distributions(analysis, family)
    if analysis.trials is not None and len(analysis.trials):
        figures["success"] = success_bars(analysis)
    if tables is not None:
        paths = trial_paths(analysis, tables, every)
        if paths:
            figures["trajectories"] = trajectory_plot(paths, analysis.conditions)
    return figures


def figure_png(fig: Figure, dpi: int = 110) -> bytes:
    """The figure as PNG bytes."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def save_figures(figures: dict[str, Figure], folder: str | Path) -> dict[str, Path]:
    """Write each figure as ``NAME.png`` into ``folder``; returns name -> path."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        out = {}
        for name, fig in figures.items():
            out[name] = folder / f"{name}.png"
            out[name].write_bytes(figure_png(fig))
    except OSError as exc:
        raise OutputError(f"cannot write figures into {folder}: {exc.strerror or exc}") from exc
    return out
