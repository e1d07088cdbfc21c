"""A study on the short protocol with one enrolled participant, on the ``database`` of
tests/app/conftest.py (SQLite file and PostgreSQL), and a walk through its protocol."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import pytest
from sqlalchemy import event, text
from sqlalchemy.orm import Session

from app import storage
from app.db import Database
from app.db.models import Participant
from app.services.flow import Flow, Where
from app.services.protocols import condition_plan, protocol_text
from study_protocol import get_instrument, parse_protocol

#: the tables a protocol step writes (the samples are the live loop's, not a step's)
STEP_TABLES = ("participants", "condition_runs", "trials", "events", "questionnaire_responses")

T = TypeVar("T")


@pytest.fixture
def study_id(database: Database) -> int:
    name, yaml_text = protocol_text("short")
    with database.session() as s:
        return storage.create_study(s, name="atomic", protocol_name=name, protocol_yaml=yaml_text).id


@pytest.fixture
def participant_id(database: Database, study_id: int) -> int:
    protocol = parse_protocol(protocol_text("short")[1], "short")
    with database.session() as s:
        participant, _ = storage.enrol_participant(
            s, study_id=study_id, plan=lambda index: condition_plan(protocol, index))
        return participant.id


def answers_of(instrument_id: str) -> dict[str, int]:
    """A full, valid set of answers: every item at the scale's lowest value."""
    instrument = get_instrument(instrument_id)
    return {item.id: instrument.minimum for item in instrument.items}


def next_step(flow: Flow, where: Where, trial_id: int | None = None) -> Callable[[Session, Participant], object]:
    """The call that takes the session one step on from ``where``; ``trial_id``: the running
    trial, which a completed trial ends with a grab at 1 s and a pour at 2 s."""
    step, state = where.step, where.state
    assert step is not None  # the session goes on
    if step.kind == "consent":
        return lambda db, p: flow.consent(db, p)
    if step.kind == "trial" and not state.running:
        return lambda db, p: flow.start_trial(db, p, step.id)
    if step.kind == "trial":
        assert trial_id is not None  # a running trial
        return lambda db, p: flow.end_trial(db, p, trial_id, completed=True, resets=1, gripper_toggles=2,
                                            subtasks={"grab": 1.0, "pour": 2.0}, active_s=3.0,
                                            paused_s=0.5, waited_s=0.25)
    if step.kind == "questionnaire":
        instrument = step.instrument
        assert instrument is not None
        return lambda db, p: flow.submit(db, p, step.id, answers_of(instrument))
    return lambda db, p: flow.finish(db, p)


def where_now(database: Database, flow: Flow, participant_id: int) -> tuple[Where, int | None]:
    """The participant's state and running trial's id, read afresh."""
    with database.session() as s:
        running = storage.running_trial(s, participant_id=participant_id)
        return flow.where(s, storage.get_participant(s, participant_id=participant_id)), \
            None if running is None else running.id


def run_step(database: Database, participant_id: int, call: Callable[[Session, Participant], T]) -> T:
    """``call`` in a session of its own, as a request has."""
    with database.session() as s:
        return call(s, storage.get_participant(s, participant_id=participant_id))


def snapshot(database: Database) -> dict[str, list[tuple]]:
    """Every committed row of the tables a step writes, read on a fresh connection."""
    with database.engine.connect() as c:
        return {t: sorted(map(tuple, c.execute(text(f"SELECT * FROM {t}"))), key=repr) for t in STEP_TABLES}


def session_events(database: Database, participant_id: int) -> list[dict]:
    with database.session() as s:
        return [e.payload for e in storage.list_events(s, participant_id=participant_id, kind="session")]


def stored_answers(database: Database, participant_id: int) -> int:
    with database.session() as s:
        return len(storage.list_questionnaires(s, participant_id=participant_id))


class InjectedFault(Exception):
    """The failure a :class:`WriteFault` injects."""


class WriteFault:
    """Makes the ``n``-th write statement (INSERT, UPDATE, DELETE) after :meth:`arm`, or the
    next commit, fail, as a database that drops its connection mid-step would."""

    def __init__(self, database: Database) -> None:
        self._nth: int | None = None
        self._commit = False
        self.writes = 0
        self.fired = False
        event.listen(database.engine, "before_cursor_execute", self._statement)
        event.listen(database.engine, "commit", self._committing)

    def arm(self, nth: int | None = None, *, commit: bool = False) -> None:
        self._nth, self._commit, self.writes, self.fired = nth, commit, 0, False

    def disarm(self) -> None:
        self.arm(None)

    def _statement(self, _conn, _cursor, statement: str, *_args) -> None:
        if statement.lstrip().split(None, 1)[0].upper() not in ("INSERT", "UPDATE", "DELETE"):
            return
        self.writes += 1
        if self._nth is not None and self.writes == self._nth:
            self._nth, self.fired = None, True
            raise InjectedFault(f"write {self.writes} failed: {statement.split(chr(10))[0][:80]}")

    def _committing(self, _conn) -> None:
        if self._commit:
            self._commit, self.fired = False, True
            raise InjectedFault("the commit failed")


@pytest.fixture
def write_fault(database: Database) -> WriteFault:
    return WriteFault(database)
