"""The bundled protocols: the paper's study (default) and a short one for demos and tests."""

from __future__ import annotations

from itertools import permutations

from study_protocol import assign, build_plan, load_protocol
from study_protocol.blinding import REVEALING_NAMES, map_name, revealed_name


def test_default_is_the_papers_study():
    p = load_protocol("default")
    assert p.condition_ids == ("ms", "noah", "ae_loss", "scl")
    assert p.first == "ms" and p.condition("ms").kind == "mode_switching" and p.condition("ms").map is None
    assert set(p.counterbalanced) == {"noah", "ae_loss", "scl"}
    for cid in ("noah", "ae_loss", "scl"):
        assert p.condition(cid).kind == "action_map" and p.condition(cid).map == f"maps/{cid}"
    assert [(t.kind, t.duration_s) for t in p.trials] == [
        ("training", 120), ("training", 120), ("test", 180), ("test", 180)]
    assert p.questionnaires == ("nasa_tlx", "likert")
    assert p.outcomes == ("grab", "pour", "dispose")
    assert p.counterbalancing == "latin_square"


def test_default_labels_are_neutral_and_distinct():
    p = load_protocol("default")
    labels = [c.label for c in p.conditions]
    assert labels == ["Method A", "Method B", "Method C", "Method D"]
    names = REVEALING_NAMES + tuple(map_name(c.map) for c in p.conditions if c.map) + p.condition_ids[1:]
    assert all(revealed_name(label, names) is None for label in labels)


def test_default_session_has_every_step_of_the_paper():
    p = load_protocol("default")
    plan = build_plan(p, assign(p, 0))
    trials = [s for s in plan.steps if s.kind == "trial"]
    assert len(plan.steps) == 1 + 4 * (4 + 2) + 1
    assert len(trials) == 16 and sum(s.duration_s for s in trials) == 4 * (2 * 120 + 2 * 180)
    assert plan.steps[1].condition_id == "ms"


def test_six_participants_cover_every_order_of_the_three_maps():
    p = load_protocol("default")
    orders = {assign(p, k).order for k in range(6)}
    assert orders == {("ms", *rest) for rest in permutations(("noah", "ae_loss", "scl"))}


def test_short_has_the_same_conditions_with_trials_of_a_few_seconds():
    default, short = load_protocol("default"), load_protocol("short")
    assert short.conditions == default.conditions
    assert (short.first, short.counterbalanced) == (default.first, default.counterbalanced)
    assert short.questionnaires == default.questionnaires
    assert [t.kind for t in short.trials] == ["training", "test"]
    assert all(t.duration_s <= 10 for t in short.trials)
