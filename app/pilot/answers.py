"""Questionnaire answers of synthetic participants from a seeded model.

Each condition has a latent quality q in [0, 1] (given, or drawn from the seed for
a condition the model does not know). A participant's answer to an item is the
item's mean for that quality plus a personal offset (the same for all of that
person's items) and item noise, rounded to the scale's step and clipped to its
range. NASA-TLX items rise with workload (100: very high; for ``performance``,
failure), so their mean falls with q; Likert items (7: strongly agree) rise with q.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

#: a plausible ordering for the paper's conditions (mode switching the hardest to use)
DEFAULT_QUALITY = {"ms": 0.35, "noah": 0.7, "ae_loss": 0.5, "scl": 0.65}


@dataclass
class QuestionnaireModel:
    """quality: condition id -> q in [0, 1]; person_sd and item_sd: noise as a fraction of
    the scale's range; seed: the same seed gives the same answers."""

    seed: int = 0
    quality: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_QUALITY))
    person_sd: float = 0.08
    item_sd: float = 0.12

    def quality_of(self, condition_id: str) -> float:
        if condition_id in self.quality:
            return float(min(max(self.quality[condition_id], 0.0), 1.0))
        digest = sum((i + 1) * ord(c) for i, c in enumerate(condition_id))
        return float(np.random.default_rng([self.seed, digest]).uniform(0.2, 0.8))

    def answer(self, participant: int, condition_id: str, instrument: Mapping) -> dict[str, int]:
        """Answers {item id: value} of ``participant`` (an index) about ``condition_id`` to
        ``instrument`` (as ``GET /api/p/{token}/instruments/{id}`` gives it: id, minimum,
        maximum, step, items)."""
        lo, hi, step = int(instrument["minimum"]), int(instrument["maximum"]), int(instrument["step"])
        span = hi - lo
        q = self.quality_of(condition_id)
        digest = sum((i + 1) * ord(c) for i, c in enumerate(f"{condition_id}/{instrument['id']}"))
        person = np.random.default_rng([self.seed, participant]).normal(0.0, self.person_sd)
        rng = np.random.default_rng([self.seed, participant, digest])
        rises_with_quality = instrument["id"] != "nasa_tlx"
        centre = (0.1 + 0.8 * q) if rises_with_quality else (0.9 - 0.8 * q)
        out = {}
        for item in instrument["items"]:
            fraction = centre + (person if rises_with_quality else -person) + rng.normal(0.0, self.item_sd)
            value = lo + step * round(min(max(fraction, 0.0), 1.0) * span / step)
            out[item["id"]] = int(min(max(value, lo), hi))
        return out
