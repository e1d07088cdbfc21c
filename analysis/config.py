"""Options of the study statistics, validated once (no heavy imports: the CLI reads the
choices from here when it builds its parser)."""

from __future__ import annotations

from dataclasses import dataclass

from analysis.errors import ConfigError

#: corrections scikit-posthocs accepts for the pairs (``none``: no correction)
CORRECTIONS = ("bonferroni", "holm", "sidak", "holm-sidak", "simes-hochberg", "hommel", "fdr_bh",
               "fdr_by", "none")
PAIRED_POSTHOCS = ("wilcoxon", "conover")
#: corrections of Dunn's pairs reported beside the chosen one, in the report and the JSON
DUNN_ALSO_REPORTED = ("none", "bonferroni", "holm")


@dataclass(frozen=True)
class StatsConfig:
    """Options of the tests, checked once here.

    alpha: significance level of every test and pair.
    correction: correction of Dunn's pairs (the paper's analysis). ``none`` by default: the
        paper names no correction, and scikit-posthocs applies none unless asked; the
        pairs' p-values under :data:`DUNN_ALSO_REPORTED` are given beside it.
    paired_posthoc: ``wilcoxon`` (signed-rank per pair) or ``conover`` (Conover-Friedman).
    paired_correction: correction of the paired post-hoc tests.
    """

    alpha: float = 0.05
    correction: str = "none"
    paired_posthoc: str = "wilcoxon"
    paired_correction: str = "holm"

    def __post_init__(self) -> None:
        if not isinstance(self.alpha, float | int) or not 0 < self.alpha < 1:
            raise ConfigError(f"alpha must be between 0 and 1, got {self.alpha!r}")
        for name in ("correction", "paired_correction"):
            if getattr(self, name) not in CORRECTIONS:
                raise ConfigError(f"unknown {name.replace('_', ' ')} {getattr(self, name)!r}; "
                                  f"choose one of {', '.join(CORRECTIONS)}")
        if self.paired_posthoc not in PAIRED_POSTHOCS:
            raise ConfigError(f"unknown paired post-hoc test {self.paired_posthoc!r}; choose "
                              f"{' or '.join(PAIRED_POSTHOCS)}")


__all__ = ["CORRECTIONS", "DUNN_ALSO_REPORTED", "PAIRED_POSTHOCS", "StatsConfig"]
