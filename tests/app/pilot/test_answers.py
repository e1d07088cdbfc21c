"""The questionnaire model of synthetic participants: on the scale, seeded, ordered by quality."""

from __future__ import annotations

import numpy as np

from app.pilot.answers import QuestionnaireModel
from study_protocol import get_instrument, validate_response


def instrument(name: str) -> dict:
    i = get_instrument(name)
    return {"id": i.id, "minimum": i.minimum, "maximum": i.maximum, "step": i.step,
            "items": [item.model_dump() for item in i.items]}


def test_answers_are_valid_responses_and_reproducible():
    model = QuestionnaireModel(seed=3)
    for name in ("nasa_tlx", "likert"):
        for p in range(20):
            answers = model.answer(p, "noah", instrument(name))
            assert validate_response(name, answers) == answers  # on the scale, on its step, every item
            assert answers == QuestionnaireModel(seed=3).answer(p, "noah", instrument(name))
    assert any(QuestionnaireModel(seed=4).answer(p, "noah", instrument("likert"))
               != model.answer(p, "noah", instrument("likert")) for p in range(5))


def test_better_conditions_get_better_ratings_and_less_workload():
    model = QuestionnaireModel(seed=0, quality={"good": 0.9, "bad": 0.2})
    mean = lambda cid, name: np.mean([list(model.answer(p, cid, instrument(name)).values())  # noqa: E731
                                      for p in range(40)])
    assert mean("good", "likert") > mean("bad", "likert") + 2
    assert mean("good", "nasa_tlx") < mean("bad", "nasa_tlx") - 25
    assert 0.2 <= model.quality_of("unknown") <= 0.8  # drawn from the seed
