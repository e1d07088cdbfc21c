"""The answers the dashboard shows: a participant's responses with their raw TLX, and a study's
medians per condition, withdrawn participants left out."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from sqlalchemy.orm import Session

from app import storage
from app.db.models import Participant
from app.services import answers
from app.services.flow import Flow
from app.services.protocols import condition_plan, protocol_text
from study_protocol import parse_protocol
from tests.app.services.conftest import answers_of, next_step, run_step, where_now

TLX_ITEMS = ("mental", "physical", "temporal", "performance", "effort", "frustration")


def _submit(flow: Flow, step_id: str, answers: dict) -> Callable[[Session, Participant], object]:
    """The call that submits ``answers`` at ``step_id``."""
    return lambda db, p: flow.submit(db, p, step_id, answers)


def answer_first_condition(database, flow, participant_id: int, tlx: list[int], likert: int) -> None:
    """Take the participant through the first condition's trials and answer its questionnaires."""
    while True:
        where, trial_id = where_now(database, flow, participant_id)
        step = where.step
        assert step is not None  # the session goes on
        if step.kind == "questionnaire" and step.instrument == "nasa_tlx":
            given = dict(zip(TLX_ITEMS, tlx, strict=True))
            run_step(database, participant_id, _submit(flow, step.id, given))
        elif step.kind == "questionnaire":
            given = {item: likert for item in answers_of("likert")}
            run_step(database, participant_id, _submit(flow, step.id, given))
            return
        else:
            run_step(database, participant_id, next_step(flow, where, trial_id))


def test_answers_per_participant_and_medians_per_condition(database, study_id, participant_id):
    flow = Flow()
    protocol = parse_protocol(protocol_text("short")[1], "short")
    with database.session() as s:
        others = [storage.enrol_participant(s, study_id=study_id, plan=lambda i: condition_plan(protocol, i))[0].id
                  for _ in range(2)]
    answer_first_condition(database, flow, participant_id, [10, 20, 30, 40, 50, 60], likert=2)
    answer_first_condition(database, flow, others[0], [20, 20, 20, 20, 20, 20], likert=6)
    answer_first_condition(database, flow, others[1], [100, 100, 100, 100, 100, 100], likert=7)
    with database.session() as s:
        flow.withdraw(s, storage.get_participant(s, participant_id=others[1]))  # left out of the medians

    with database.session() as s:
        mine = answers.participant_answers(s, storage.get_participant(s, participant_id=participant_id))
        summary = answers.study_summary(s, study_id, protocol)
    assert [(r["condition_id"], r["instrument"], r["position"]) for r in mine] == [("ms", "likert", 1),
                                                                                   ("ms", "nasa_tlx", 1)]
    tlx = next(r for r in mine if r["instrument"] == "nasa_tlx")
    assert list(tlx["answers"]) == list(TLX_ITEMS) and tlx["raw_tlx"] == pytest.approx(35.0)
    assert next(r for r in mine if r["instrument"] == "likert")["raw_tlx"] is None

    by = {(r["condition_id"], r["instrument"]): r for r in summary}
    assert len(summary) == 4 * 2  # every condition and questionnaire of the protocol, answered or not
    assert by[("ms", "nasa_tlx")]["n"] == 2 and by[("ms", "nasa_tlx")]["raw_tlx_median"] == pytest.approx(27.5)
    assert by[("ms", "nasa_tlx")]["item_medians"]["frustration"] == pytest.approx(40.0)
    assert by[("ms", "likert")]["item_medians"] == dict.fromkeys(answers_of("likert"), 4.0)
    assert by[("noah", "likert")]["n"] == 0 and by[("noah", "likert")]["item_medians"]["control"] is None
