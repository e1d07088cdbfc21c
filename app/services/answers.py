"""The questionnaire answers as the experimenter reads them on the dashboard: one
participant's responses, and a study's summary per condition so far.

The analysis (``analysis/``) is where the tests are made; this is only for watching a
study as it goes: the raw NASA-TLX score (the mean of its six ratings) and medians.
"""

from __future__ import annotations

from statistics import median
from typing import Any

from sqlalchemy.orm import Session

from app import storage
from app.db.models import Participant
from study_protocol import Protocol, get_instrument
from study_protocol.tlx import tlx_raw_score

TLX = "nasa_tlx"


def participant_answers(db: Session, participant: Participant) -> list[dict[str, Any]]:
    """Every response of the participant, by condition position: condition_id, label,
    position, instrument, title, submitted_at, answers {item: value} in the
    instrument's item order, raw_tlx (NASA-TLX only, else None)."""
    runs = {run.condition_id: run for run in participant.condition_runs}
    out = []
    for response in storage.list_questionnaires(db, participant_id=participant.id):
        run = runs[response.condition_id]
        instrument = get_instrument(response.instrument)
        answers = {item: response.answers[item] for item in instrument.item_ids if item in response.answers}
        out.append({"condition_id": run.condition_id, "label": run.label, "position": run.position,
                    "instrument": instrument.id, "title": instrument.title, "submitted_at": response.submitted_at,
                    "answers": answers, "raw_tlx": raw_tlx(response.instrument, response.answers)})
    return out


def raw_tlx(instrument: str, answers: dict[str, Any]) -> float | None:
    """The raw TLX score of a NASA-TLX response (0 to 100), None for other instruments."""
    return tlx_raw_score(answers) if instrument == TLX else None


def study_summary(db: Session, study_id: int, protocol: Protocol) -> list[dict[str, Any]]:
    """Per condition (protocol order) and instrument: n (participants who answered, withdrawn
    ones left out as in the analysis), raw_tlx_median (NASA-TLX) and the median of each item."""
    collected: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for participant in storage.list_participants(db, study_id=study_id):
        if participant.status is storage.ParticipantStatus.withdrawn:
            continue
        for response in storage.list_questionnaires(db, participant_id=participant.id):
            collected.setdefault((response.condition_id, response.instrument), []).append(response.answers)
    out = []
    for condition in protocol.conditions:
        for instrument_id in protocol.questionnaires:
            instrument = get_instrument(instrument_id)
            responses = collected.get((condition.id, instrument_id), [])
            items = {item: _median([r[item] for r in responses if item in r]) for item in instrument.item_ids}
            out.append({"condition_id": condition.id, "label": condition.label, "instrument": instrument_id,
                        "title": instrument.title, "n": len(responses), "item_medians": items,
                        "raw_tlx_median": _median([tlx_raw_score(r) for r in responses])
                        if instrument_id == TLX else None})
    return out


def _median(values: list[float]) -> float | None:
    return float(median(values)) if values else None
