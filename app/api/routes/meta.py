"""``GET /api/meta``: the words and limits the pages share with the server, so that the
JavaScript reads them instead of copying them: the subtasks (ids in task order, with what
each asks of the participant), the participant WebSocket's message kinds and buttons,
and the longest demonstration recording. Public: nothing in it names a condition or a map.
"""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel

from app.live.input import BUTTONS, INPUT_KINDS, MAX_FRAME_BYTES, MESSAGE_TYPES
from app.services.demos import MAX_RECORDING_S
from study_protocol import SUBTASK_TEXT, SUBTASKS

router = APIRouter(prefix="/api", tags=["meta"])

#: what the server sends on the participant WebSocket (app.live: pong, error, status, control)
SERVER_MESSAGE_TYPES = ("pong", "error", "status", "control")


class SubtaskOut(BaseModel):
    id: str
    text: str


class MessagesOut(BaseModel):
    client: list[str]  # the ``type`` of each message a page may send
    server: list[str]  # the ``type`` of each message the server sends
    buttons: list[str]  # the press counters of an input message
    input_kinds: list[str]  # a page message's ``input``
    max_frame_bytes: int


class MetaOut(BaseModel):
    subtasks: list[SubtaskOut]
    messages: MessagesOut
    max_recording_s: float  # one demonstration recording [s]


@router.get("/meta")
def meta() -> MetaOut:
    """The shared words and limits (the same for every page and session)."""
    return MetaOut(subtasks=[SubtaskOut(id=s.value, text=SUBTASK_TEXT[s]) for s in SUBTASKS],
                   messages=MessagesOut(client=list(MESSAGE_TYPES), server=list(SERVER_MESSAGE_TYPES),
                                        buttons=list(BUTTONS), input_kinds=list(INPUT_KINDS),
                                        max_frame_bytes=MAX_FRAME_BYTES),
                   max_recording_s=MAX_RECORDING_S)
