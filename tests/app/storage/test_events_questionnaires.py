"""The event log and questionnaire responses (one submission per condition and instrument)."""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from app import storage
from app.db.models import Event, QuestionnaireResponse

TLX = {"mental": 40, "physical": 10, "temporal": 55, "performance": 30, "effort": 60,
       "frustration": 25}
LIKERT = {"intuitive": 6, "precise": 5, "smoothness": 6, "undo": 4, "control": 5}


def test_events_are_stored_in_time_order(session, participant, trial):
    events = [storage.NewEvent(kind="reset", trial_id=trial.id, payload={"t": 12.5}),
              storage.NewEvent(kind="input_lost", payload={"stale_ms": 300})]
    storage.add_events(session, participant_id=participant.id, events=events)
    storage.add_event(session, participant_id=participant.id, kind="page_hidden")
    stored = storage.list_events(session, participant_id=participant.id)
    assert [e.kind for e in stored] == ["reset", "input_lost", "page_hidden"]
    assert stored[0].payload == {"t": 12.5} and stored[0].trial_id == trial.id
    assert stored[2].payload == {} and stored[2].trial_id is None
    assert all(e.time.tzinfo is not None for e in stored)


@pytest.mark.parametrize(("payload", "message"), [
    ({"x": float("nan")}, "must be JSON"),
    ({"x": object()}, "must be JSON"),
])
def test_a_bad_event_stores_none_of_its_batch(session, participant, payload, message):
    events = [storage.NewEvent(kind="ok"), storage.NewEvent(kind="bad", payload=payload)]
    with pytest.raises(storage.InvalidValueError, match=message):
        storage.add_events(session, participant_id=participant.id, events=events)
    assert session.scalar(sa.select(sa.func.count()).select_from(Event)) == 0


def test_events_must_name_a_trial_of_the_same_participant(session, study, plan, trial):
    other, _ = storage.enrol_participant(session, study_id=study.id, plan=plan)
    with pytest.raises(storage.InvalidValueError, match="belongs to another participant"):
        storage.add_event(session, participant_id=other.id, kind="reset", trial_id=trial.id)
    with pytest.raises(storage.NotFoundError, match="no trial with id 555"):
        storage.add_event(session, participant_id=other.id, kind="reset", trial_id=555)
    with pytest.raises(storage.NotFoundError, match="no participant with id 556"):
        storage.add_event(session, participant_id=556, kind="reset")


def test_questionnaires_are_saved_per_condition(session, participant):
    storage.save_questionnaire(session, participant_id=participant.id, condition_id="noah",
                               instrument="likert", answers=LIKERT)
    storage.save_questionnaire(session, participant_id=participant.id, condition_id="ms",
                               instrument="nasa_tlx", answers=TLX)
    storage.save_questionnaire(session, participant_id=participant.id, condition_id="ms",
                               instrument="likert", answers=LIKERT)
    stored = storage.list_questionnaires(session, participant_id=participant.id)
    assert [(r.condition_id, r.instrument) for r in stored] == [
        ("ms", "likert"), ("ms", "nasa_tlx"), ("noah", "likert")]
    assert stored[1].answers == TLX and stored[1].submitted_at.tzinfo is not None
    assert storage.has_submitted(session, participant_id=participant.id, condition_id="ms",
                                 instrument="nasa_tlx")
    assert not storage.has_submitted(session, participant_id=participant.id, condition_id="scl",
                                     instrument="nasa_tlx")


def test_a_double_submission_is_refused_and_the_first_answers_stay(session, participant):
    storage.save_questionnaire(session, participant_id=participant.id, condition_id="noah",
                               instrument="nasa_tlx", answers=TLX)
    with pytest.raises(storage.DuplicateSubmissionError,
                       match="P001 has already submitted nasa_tlx for condition 'noah' "
                             r"\(position 2\)"):
        storage.save_questionnaire(session, participant_id=participant.id, condition_id="noah",
                                   instrument="nasa_tlx", answers={**TLX, "mental": 99})
    [row] = session.scalars(sa.select(QuestionnaireResponse)).all()
    assert row.answers["mental"] == 40
    # the session is still usable after the refusal
    storage.save_questionnaire(session, participant_id=participant.id, condition_id="noah",
                               instrument="likert", answers=LIKERT)


@pytest.mark.parametrize(("answers", "message"), [
    ({}, "non-empty mapping"),
    ({"mental": "high"}, "item 'mental' must have a finite number"),
    ({"mental": True}, "item 'mental' must have a finite number"),
    ({"mental": float("inf")}, "item 'mental' must have a finite number"),
])
def test_answers_must_be_numbers(session, participant, answers, message):
    with pytest.raises(storage.InvalidValueError, match=message):
        storage.save_questionnaire(session, participant_id=participant.id, condition_id="ms",
                                   instrument="nasa_tlx", answers=answers)


def test_answers_for_a_condition_not_assigned_are_refused(session, participant):
    with pytest.raises(storage.NotFoundError, match="'ae' is not assigned"):
        storage.save_questionnaire(session, participant_id=participant.id, condition_id="ae",
                                   instrument="likert", answers=LIKERT)


def test_a_withdrawn_participant_submits_nothing(session, participant):
    storage.withdraw(session, participant_id=participant.id)
    with pytest.raises(storage.ParticipantWithdrawnError):
        storage.save_questionnaire(session, participant_id=participant.id, condition_id="ms",
                                   instrument="likert", answers=LIKERT)
