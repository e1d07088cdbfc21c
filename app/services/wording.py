"""What the dashboard says of a participant's status and step, in words an experimenter reads.

The stored vocabularies (``ParticipantStatus``, the session's ``status``, step ids such as
``c2.trial3``) stay as they are in the database and the exports; the dashboard shows these
phrases beside them, made here once so that every page says the same.
"""

from __future__ import annotations

from study_protocol.instruments import INSTRUMENTS
from study_protocol.plan import SessionPlan, Step

#: participant status -> the phrase; the session's own status adds nothing to these, except
#: for an active participant whose session is already complete (the finish is not stored yet)
_STATUS = {
    "enrolled": "enrolled, not started",
    "active": "taking part",
    "completed": "completed",
    "withdrawn": "withdrawn",
}


def status_text(participant_status: str, session_status: str) -> str:
    """``"taking part"``, ``"completed"``, ...: one phrase for the participant's status and
    their session's (``active``, ``complete``, ``withdrawn``), which agree but for a moment."""
    text = _STATUS.get(participant_status, participant_status)
    if participant_status in ("enrolled", "active") and session_status == "complete":
        return f"{text} (every step done)"
    if participant_status != "withdrawn" and session_status == "withdrawn":
        return f"{text} (withdrawing)"
    return text


def step_text(plan: SessionPlan, step: Step | None, session_status: str) -> str:
    """The participant's current step as a sentence fragment, e.g. ``"condition 2 of 4, sac
    (Method B): test trial 2 of 2"`` (the trial's place among the condition's trials,
    training and test, as the participant's screen says it); ``"consent"``; ``"none: every step done"``."""
    if step is None:
        return "none: every step done" if session_status == "complete" else "none: withdrawn"
    if step.kind == "consent":
        return "consent"
    if step.kind == "final":
        return "the end screen"
    conditions = max((s.position or 0) for s in plan.steps)
    where = f"condition {step.position} of {conditions}, {step.condition_id} ({step.condition_label})"
    if step.kind == "trial":  # counted as the participant's screen counts: "Test trial 2 of 2"
        trials = sum(1 for s in plan.steps if s.kind == "trial" and s.position == step.position)
        return f"{where}: {step.trial_kind} trial {step.trial_index} of {trials}"
    instrument = INSTRUMENTS.get(step.instrument or "")
    return f"{where}: questionnaire, {instrument.title if instrument else step.instrument}"
