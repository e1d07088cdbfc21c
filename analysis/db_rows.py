"""The rows of the tidy tables, read from a teleop-study database (one dict per row).

Shared by the export (which writes them) and by ``analyze --db`` (which parses
them exactly as it parses the CSV files), so the two give the same numbers.
Participants who withdrew contribute their ``participants`` row only, unless
``include_withdrawn``; then every row of theirs is kept and has ``withdrawn`` set.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Connection, func, inspect, select

from analysis.db import (
    ADMIN_USERS,
    ASSIGNMENTS,
    CONDITION_RUNS,
    EVENTS,
    PARTICIPANTS,
    QUESTIONNAIRES,
    TRIALS,
    StudyDatabase,
)
from study_protocol import INSTRUMENTS

#: payload keys that could identify a person (experimenter names, addresses, tokens)
IDENTIFYING_KEYS = frozenset({
    "by", "token", "token_hash", "client", "ip", "remote_addr", "address", "user_agent",
    "username", "user", "admin", "email",
})

#: the event the server logs for each applied mode switch (``app.live.runtime``)
MODE_EVENT = "mode"
#: the reason the server wrote when an experimenter withdrew a participant without giving one
#: (before the name went to the payload's ``by``); the name is taken out of it
_UNNAMED_REASON = "withdrawn by {}"

Row = dict[str, Any]
#: (participant code, condition, position, trial_index, attempt) of a trial
TrialKey = tuple[str, str, int, int, int]


@dataclass(frozen=True)
class StudyScope:
    """Which participants of the study the rows cover."""

    database: StudyDatabase
    include_withdrawn: bool = False

    def participant_filter(self):  # a SQL condition on PARTICIPANTS
        condition = PARTICIPANTS.c.study_id == self.database.study_id
        if not self.include_withdrawn:
            condition = condition & (PARTICIPANTS.c.status != "withdrawn")
        return condition


def participant_rows(connection: Connection, scope: StudyScope) -> Iterator[Row]:
    """Every participant of the study (withdrawn ones too: their status says so)."""
    query = (select(PARTICIPANTS, ASSIGNMENTS.c.condition_order, ASSIGNMENTS.c.method,
                    ASSIGNMENTS.c.latin_square_row, ASSIGNMENTS.c.seed)
             .select_from(PARTICIPANTS.outerjoin(
                 ASSIGNMENTS, ASSIGNMENTS.c.participant_id == PARTICIPANTS.c.id))
             .where(PARTICIPANTS.c.study_id == scope.database.study_id)
             .order_by(PARTICIPANTS.c.enrolment_index))
    reasons = withdrawal_reasons(connection, scope)
    for r in connection.execute(query).mappings():
        order = _json(r["condition_order"]) or []
        yield {"participant_id": r["code"], "enrolment_index": r["enrolment_index"],
               "status": r["status"], "withdrawn_at": r["withdrawn_at"],
               "condition_order": " ".join(str(c) for c in order),
               "assignment_method": r["method"], "latin_square_row": r["latin_square_row"],
               "assignment_seed": r["seed"], "withdrawal_reason": reasons.get(r["id"])}


def withdrawal_reasons(connection: Connection, scope: StudyScope) -> dict[int, str]:
    """participant id -> the ``reason`` of their ``withdrawn`` event (the last one), with an
    experimenter's name taken out (:func:`unnamed`)."""
    names = experimenter_names(connection)
    query = (select(EVENTS.c.participant_id, EVENTS.c.payload)
             .select_from(EVENTS.join(PARTICIPANTS, PARTICIPANTS.c.id == EVENTS.c.participant_id))
             .where((PARTICIPANTS.c.study_id == scope.database.study_id)
                    & (EVENTS.c.kind == "withdrawn"))
             .order_by(EVENTS.c.time, EVENTS.c.id))
    reasons: dict[int, str] = {}
    for participant_id, payload in connection.execute(query):
        payload = _json(payload)
        reason = payload.get("reason") if isinstance(payload, Mapping) else None
        if isinstance(reason, str) and reason.strip():
            reasons[participant_id] = unnamed(reason, names)
    return reasons


def experimenter_names(connection: Connection) -> frozenset[str]:
    """The user names of the dashboard's accounts (none in a database without the table)."""
    if not inspect(connection).has_table("admin_users"):
        return frozenset()
    return frozenset(n for n in connection.scalars(select(ADMIN_USERS.c.username)) if n)


def unnamed(reason: str, names: frozenset[str]) -> str:
    """``reason`` with an experimenter's name replaced, where the server wrote one itself."""
    for name in names:
        if reason == _UNNAMED_REASON.format(name):
            return _UNNAMED_REASON.format("the experimenter")
    return reason


def _withdrawn(status: Any) -> bool:
    return status == "withdrawn"


def _trial_query(scope: StudyScope):
    return (select(TRIALS, CONDITION_RUNS.c.condition_id, CONDITION_RUNS.c.position,
                   PARTICIPANTS.c.code, PARTICIPANTS.c.status.label("participant_status"))
            .select_from(TRIALS.join(CONDITION_RUNS, CONDITION_RUNS.c.id == TRIALS.c.condition_run_id)
                         .join(PARTICIPANTS, PARTICIPANTS.c.id == CONDITION_RUNS.c.participant_id))
            .where(scope.participant_filter())
            .order_by(PARTICIPANTS.c.enrolment_index, CONDITION_RUNS.c.position,
                      TRIALS.c.trial_index, TRIALS.c.attempt, TRIALS.c.id))


def trial_rows(connection: Connection, scope: StudyScope) -> Iterator[Row]:
    """Every trial, whatever its status (the ``status`` column says which were completed)."""
    switches = mode_switches(connection, scope)
    for r in connection.execute(_trial_query(scope)).mappings():
        final = r["override_outcome"] if r["override_outcome"] is not None else r["outcome"]
        yield {"participant_id": r["code"], "condition": r["condition_id"],
               "position": r["position"], "trial_index": r["trial_index"],
               "trial_kind": r["kind"], "duration_s": r["duration_s"], "resets": r["resets"],
               "paused_s": r["paused_s"], "waited_s": r["waited_s"],
               "grab": r["grab_s"] is not None, "pour": r["pour_s"] is not None,
               "dispose": r["dispose_s"] is not None, "outcome": final, "status": r["status"],
               "attempt": r["attempt"], "step_id": r["step_id"],
               "gripper_toggles": r["gripper_toggles"], "grab_s": r["grab_s"],
               "pour_s": r["pour_s"], "dispose_s": r["dispose_s"],
               "outcome_automatic": r["outcome"],
               "outcome_overridden": r["override_outcome"] is not None,
               "override_note": r["override_note"], "started_at": r["started_at"],
               "ended_at": r["ended_at"], "mode_switches": switches.get(r["id"], 0),
               "withdrawn": _withdrawn(r["participant_status"])}


def mode_switches(connection: Connection, scope: StudyScope) -> dict[int, int]:
    """trial id -> how many ``mode`` events it logged (trials without any are absent).

    The events are exact: the loop logs one per switch it applied. The samples' buttons
    bit2 is not: several presses in one step set it once, and under an action map a
    press sets it but switches nothing.
    """
    query = (select(EVENTS.c.trial_id, func.count())
             .select_from(EVENTS.join(TRIALS, TRIALS.c.id == EVENTS.c.trial_id)
                          .join(CONDITION_RUNS, CONDITION_RUNS.c.id == TRIALS.c.condition_run_id)
                          .join(PARTICIPANTS, PARTICIPANTS.c.id == CONDITION_RUNS.c.participant_id))
             .where(scope.participant_filter() & (EVENTS.c.kind == MODE_EVENT))
             .group_by(EVENTS.c.trial_id))
    return {trial_id: int(n) for trial_id, n in connection.execute(query)}


def trial_keys(connection: Connection, scope: StudyScope) -> dict[int, TrialKey]:
    """trial id -> (participant code, condition, position, trial_index, attempt)."""
    return {r["id"]: (r["code"], r["condition_id"], r["position"], r["trial_index"], r["attempt"])
            for r in connection.execute(_trial_query(scope)).mappings()}


def questionnaire_rows(connection: Connection, scope: StudyScope) -> Iterator[Row]:
    """One row per item answered, in the instrument's item order."""
    query = (select(QUESTIONNAIRES, CONDITION_RUNS.c.position, PARTICIPANTS.c.code,
                    PARTICIPANTS.c.status.label("participant_status"))
             .select_from(QUESTIONNAIRES.join(
                 CONDITION_RUNS, (CONDITION_RUNS.c.participant_id == QUESTIONNAIRES.c.participant_id)
                 & (CONDITION_RUNS.c.condition_id == QUESTIONNAIRES.c.condition_id))
                 .join(PARTICIPANTS, PARTICIPANTS.c.id == QUESTIONNAIRES.c.participant_id))
             .where(scope.participant_filter())
             .order_by(PARTICIPANTS.c.enrolment_index, CONDITION_RUNS.c.position,
                       QUESTIONNAIRES.c.instrument, QUESTIONNAIRES.c.id))
    for r in connection.execute(query).mappings():
        answers = _json(r["answers"]) or {}
        if not isinstance(answers, Mapping):
            answers = {"": answers}  # the parser reports it
        for item in _item_order(r["instrument"], answers):
            yield {"participant_id": r["code"], "condition": r["condition_id"],
                   "position": r["position"], "instrument": r["instrument"], "item": item,
                   "value": answers[item], "withdrawn": _withdrawn(r["participant_status"])}


def _item_order(instrument: str, answers: Mapping[str, Any]) -> list[str]:
    known = INSTRUMENTS[instrument].item_ids if instrument in INSTRUMENTS else ()
    return [i for i in known if i in answers] + [i for i in answers if i not in known]


def event_rows(connection: Connection, scope: StudyScope) -> Iterator[Row]:
    """The participants' event logs in time order, identifying payload keys removed."""
    keys = trial_keys(connection, scope)
    names = experimenter_names(connection)
    query = (select(EVENTS, PARTICIPANTS.c.code, PARTICIPANTS.c.status.label("participant_status"))
             .select_from(EVENTS.join(PARTICIPANTS, PARTICIPANTS.c.id == EVENTS.c.participant_id))
             .where(scope.participant_filter())
             .order_by(PARTICIPANTS.c.enrolment_index, EVENTS.c.time, EVENTS.c.id))
    for r in connection.execute(query).mappings():
        key = keys.get(r["trial_id"]) if r["trial_id"] is not None else None
        payload = scrub(_json(r["payload"]) or {})
        if r["kind"] == "withdrawn" and isinstance(payload, dict) \
                and isinstance(payload.get("reason"), str):
            payload["reason"] = unnamed(payload["reason"], names)
        yield {"participant_id": r["code"], "time": r["time"], "kind": r["kind"],
               "condition": key[1] if key else None, "position": key[2] if key else None,
               "trial_index": key[3] if key else None, "attempt": key[4] if key else None,
               "payload": json.dumps(payload, sort_keys=True),
               "withdrawn": _withdrawn(r["participant_status"])}


def scrub(value: Any) -> Any:
    """``value`` without the keys of :data:`IDENTIFYING_KEYS`, at any depth."""
    if isinstance(value, Mapping):
        return {k: scrub(v) for k, v in value.items() if str(k).lower() not in IDENTIFYING_KEYS}
    if isinstance(value, list):
        return [scrub(v) for v in value]
    return value


def sample_value_names(scope: StudyScope) -> list[str]:
    """The value columns of the samples table, in the database's order."""
    return [c.name for c in scope.database.samples_table().columns
            if c.name not in ("trial_id", "seq")]


def count_samples(connection: Connection, scope: StudyScope) -> int:
    """How many samples :func:`sample_rows` will give."""
    samples = scope.database.samples_table()
    query = (select(func.count()).select_from(samples.join(TRIALS, TRIALS.c.id == samples.c.trial_id)
                                              .join(CONDITION_RUNS,
                                                    CONDITION_RUNS.c.id == TRIALS.c.condition_run_id)
                                              .join(PARTICIPANTS, PARTICIPANTS.c.id
                                                    == CONDITION_RUNS.c.participant_id))
             .where(scope.participant_filter()))
    return int(connection.scalar(query) or 0)


def sample_rows(connection: Connection, scope: StudyScope, *, columns: list[str] | None = None,
                every: int = 1, batch_size: int = 5000) -> Iterator[Row]:
    """Stream samples by trial then seq, ``batch_size`` rows at a time (a server-side cursor
    on PostgreSQL): a study's samples are never all in memory.

    columns: value columns to read (default all); every: keep samples whose seq is a
    multiple of it (downsampling in the database).
    """
    keys = trial_keys(connection, scope)
    withdrawn = withdrawn_codes(connection, scope)
    samples = scope.database.samples_table()
    wanted = columns if columns is not None else sample_value_names(scope)
    query = (select(samples.c.trial_id, samples.c.seq, *(samples.c[n] for n in wanted))
             .select_from(samples.join(TRIALS, TRIALS.c.id == samples.c.trial_id)
                          .join(CONDITION_RUNS, CONDITION_RUNS.c.id == TRIALS.c.condition_run_id)
                          .join(PARTICIPANTS, PARTICIPANTS.c.id == CONDITION_RUNS.c.participant_id))
             .where(scope.participant_filter())
             .order_by(samples.c.trial_id, samples.c.seq))
    if every > 1:
        query = query.where(samples.c.seq % every == 0)
    result = connection.execution_options(stream_results=True, yield_per=batch_size).execute(query)
    for r in result.mappings():
        code, condition, position, trial_index, attempt = keys[r["trial_id"]]
        row: Row = {"participant_id": code, "condition": condition, "position": position,
                    "trial_index": trial_index, "attempt": attempt, "seq": r["seq"],
                    "withdrawn": code in withdrawn}
        for n in wanted:
            row[n] = r[n]
        yield row


def withdrawn_codes(connection: Connection, scope: StudyScope) -> frozenset[str]:
    """The codes of the study's participants who withdrew (whether their rows are kept or not)."""
    query = select(PARTICIPANTS.c.code).where(
        (PARTICIPANTS.c.study_id == scope.database.study_id) & (PARTICIPANTS.c.status == "withdrawn"))
    return frozenset(connection.scalars(query))


def _json(value: Any) -> Any:
    """A JSON column's value (SQLite may hand it over as text)."""
    if isinstance(value, str | bytes):
        try:
            return json.loads(value)
        except ValueError:
            return value
    return value
