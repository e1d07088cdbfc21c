"""Request and response bodies of the API (apart from the table models on purpose).

Participant-facing schemas carry the condition's label only, never its id, map
or variant: the study is single-blind.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


# --- admin --------------------------------------------------------------------------------
class LoginIn(Strict):
    username: str = Field(min_length=1, max_length=100)
    password: str = Field(min_length=1, max_length=1000)


class AdminOut(BaseModel):
    username: str


class StudyIn(Strict):
    name: str = Field(min_length=1, max_length=200)
    protocol: str | None = Field(None, description="a bundled protocol name: default or short")
    protocol_yaml: str | None = Field(None, max_length=200_000, description="or the protocol file's text")


class ProtocolCheckIn(Strict):
    protocol: str | None = Field(None, description="a bundled protocol name: default or short")
    protocol_yaml: str | None = Field(None, max_length=200_000, description="or the protocol file's text")


class ProtocolProblemOut(BaseModel):
    line: int | None = Field(description="1-based line of the text (null: the whole text)")
    field: str = Field(description="the field, such as conditions[1].map (empty: the whole file)")
    message: str


class ProtocolCheckOut(BaseModel):
    ok: bool = Field(description="a study can be made of this protocol")
    errors: list[ProtocolProblemOut]
    preview: dict | None = Field(None, description="the plan (conditions, order rule, trials with "
                                                   "duration_s, questionnaires, clock, steps) when ok")


class StudyOut(BaseModel):
    id: int
    name: str
    protocol_name: str
    created_at: datetime
    participants: int
    conditions: list[dict]


class EnrolIn(Strict):
    code: str | None = Field(None, min_length=1, max_length=32, pattern=r"^[A-Za-z0-9_-]+$")


class EnrolOut(BaseModel):
    id: int
    code: str
    link: str = Field(description="the participant's personal link (shown once: the token is stored hashed)")
    token: str
    condition_order: list[str]


class QuestionnaireOut(BaseModel):
    condition_id: str
    label: str
    position: int
    instrument: str
    title: str
    submitted_at: datetime
    answers: dict[str, float] = Field(description="item -> value, in the instrument's item order")
    raw_tlx: float | None = Field(description="NASA-TLX: the mean of the six ratings (0-100); else null")


class AnswerSummaryOut(BaseModel):
    condition_id: str
    label: str
    instrument: str
    title: str
    n: int = Field(description="participants who answered (withdrawn ones left out)")
    raw_tlx_median: float | None
    item_medians: dict[str, float | None]


class LinkOut(BaseModel):
    id: int
    code: str
    link: str = Field(description="the participant's new personal link (shown once: the token is stored hashed)")
    token: str


class ParticipantOut(BaseModel):
    id: int
    code: str
    status: str
    enrolment_index: int
    condition_order: list[str]
    assignment_method: str
    latin_square_row: int | None
    step: str | None
    session_status: str
    status_text: str  #: the status in words (app/services/wording.py)
    step_text: str  #: the current step in words
    live: dict | None = None


class TrialOut(BaseModel):
    id: int
    condition_id: str
    position: int
    step_id: str
    trial_index: int
    kind: str
    attempt: int
    status: str
    started_at: datetime
    ended_at: datetime | None
    duration_s: float | None
    resets: int
    gripper_toggles: int
    grab_s: float | None
    pour_s: float | None
    dispose_s: float | None
    outcome: str | None
    override_outcome: str | None
    override_by: str | None
    override_note: str | None


class OverrideIn(Strict):
    outcome: Literal["full", "no_pour", "partial", "none"]
    note: str | None = Field(None, max_length=2000)


class WithdrawIn(Strict):
    reason: str | None = Field(None, max_length=2000)


# --- participant --------------------------------------------------------------------------
class StepOut(BaseModel):
    """The step a participant is at, in the words they may see."""

    id: str
    kind: Literal["consent", "trial", "questionnaire", "final"]
    label: str | None = Field(None, description="the condition's participant-facing label")
    position: int | None = None
    conditions: int = Field(description="how many conditions the session has")
    trial_index: int | None = None
    trials_in_condition: int | None = None
    trial_kind: str | None = None
    duration_s: float | None = None
    instrument: str | None = None


class StateOut(BaseModel):
    status: Literal["active", "withdrawn", "complete"]
    step: StepOut | None
    attempt: int
    running: bool
    next: str = Field(description="what comes next, in plain words")
    view: str | None = Field(None, description="path of the live 3-D view of this session")
    live: dict | None = None
    robot: bool = Field(False, description="a real robot: it moves only while the enabling button is held")


class AnswersIn(Strict):
    answers: dict[str, Any] = Field(max_length=64, description="item id -> value; checked by the instrument")


class InstrumentOut(BaseModel):
    id: str
    title: str
    instructions: str
    minimum: int
    maximum: int
    step: int
    items: list[dict]


class ReplayTimeline(BaseModel):
    """A trial's stick input over time, for the replay's timeline (N samples, 60 Hz):
    ``t`` [s of the trial's clock], ``stick_x`` and ``stick_y`` in [-1, 1] (y up), and
    the ``buttons`` and ``flags`` bit masks of the samples (docs/design.md section 5)."""

    t: list[float]
    stick_x: list[float]
    stick_y: list[float]
    buttons: list[int]
    flags: list[int]


class ReplayOut(BaseModel):
    """An open replay: where its 3-D view and its control socket are, the trial, its
    subtask times [s] (None: not achieved) and the timeline."""

    key: str
    view: str = Field(description="path of the replay's 3-D view (the viser relay)")
    socket: str = Field(description="path of the WebSocket that plays, pauses, seeks and sets the speed")
    trial: TrialOut
    duration_s: float = Field(description="time of the last sample [s]")
    samples: int
    subtasks: dict[str, float | None]
    timeline: ReplayTimeline
