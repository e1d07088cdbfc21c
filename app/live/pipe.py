"""The messages between the server and a session's worker process (:mod:`app.live.worker`),
as pydantic models: each kind one class with a ``kind`` tag, frozen, unknown fields
refused, floats finite. They cross the pipe pickled; the receiver dispatches on the class.

To the worker (:data:`ToWorker`): the writes an :class:`~app.live.channel.InputChannel`
makes to its input state (:data:`InputUpdate`, each applied by ``apply_to``), the
requests (:class:`Request`, :class:`StartTrial`) and :class:`Close`. From the worker
(:data:`FromWorker`): :class:`Ready` or :class:`Failed` once, then :class:`Batch`
(what the loop reported, in order, and its status) and :class:`Reply`.

:class:`RemoteInputState` is the server's stand-in for the worker's input state: an
``InputChannel`` writes to it as to the real one, and each write goes out as its update.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, InstanceOf

from app.live.channel import InputState
from app.live.conditions import Condition
from app.live.errors import InputError
from app.live.input import PageMessage
from app.live.trial import ClockPolicy, TrialSummary
from app.sample import Sample


class _Pipe(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class _Refusal(_Pipe):
    """An :class:`InputError` as data (the exception is rebuilt on the worker's side)."""

    code: str
    message: str

    @staticmethod
    def of(error: InputError) -> _Refusal:
        return _Refusal(code=error.code, message=error.message)

    def error(self) -> InputError:
        return InputError(self.code, self.message)


# --- the input state's writes -------------------------------------------------------------
class SetInput(_Pipe):
    kind: Literal["set_input"] = "set_input"
    stick: tuple[float, float]  # (2,) in [-1, 1]
    presses: dict[str, int]  # button -> new presses
    at: float  # when it arrived [s, time.monotonic, one clock for every process]
    enable: bool = False  # the enabling button held

    def apply_to(self, state: InputState) -> None:
        state.set_input(self.stick, self.presses, self.at, self.enable)


class Refuse(_Pipe):
    kind: Literal["refuse"] = "refuse"
    error: _Refusal
    zero_stick: bool = True

    def apply_to(self, state: InputState) -> None:
        state.refuse(self.error.error(), self.zero_stick)


class Drop(_Pipe):
    kind: Literal["drop"] = "drop"
    warning: _Refusal | None = None

    def apply_to(self, state: InputState) -> None:
        state.drop(None if self.warning is None else self.warning.error())


class SetHidden(_Pipe):
    kind: Literal["set_hidden"] = "set_hidden"
    hidden: bool

    def apply_to(self, state: InputState) -> None:
        state.set_hidden(self.hidden)


class SetPage(_Pipe):
    kind: Literal["set_page"] = "set_page"
    page: PageMessage
    source: int

    def apply_to(self, state: InputState) -> None:
        state.set_page(self.page, self.source)


class SetRtt(_Pipe):
    kind: Literal["set_rtt"] = "set_rtt"
    rtt_ms: float

    def apply_to(self, state: InputState) -> None:
        state.set_rtt(self.rtt_ms)


class Release(_Pipe):
    kind: Literal["release"] = "release"
    source: int

    def apply_to(self, state: InputState) -> None:
        state.release(self.source)


class HandOver(_Pipe):
    kind: Literal["hand_over"] = "hand_over"
    source: int

    def apply_to(self, state: InputState) -> None:
        state.hand_over(self.source)


InputUpdate = Annotated[SetInput | Refuse | Drop | SetHidden | SetPage | SetRtt | Release | HandOver,
                        Field(discriminator="kind")]
INPUT_UPDATES = (SetInput, Refuse, Drop, SetHidden, SetPage, SetRtt, Release, HandOver)


# --- requests and the rest ------------------------------------------------------------------
Command = Literal["pause", "resume", "abort", "recover", "mark", "stats", "joint_positions"]


class Request(_Pipe):
    """A command for the loop (``pause``, ``resume``, ``abort``, ``recover``, ``mark`` with
    the subtask as ``argument``) or a question (``stats``, ``joint_positions``); answered by
    a :class:`Reply` with the same ``rid``."""

    kind: Literal["request"] = "request"
    rid: int
    command: Command
    argument: str | None = None


class StartTrial(_Pipe):
    """Start a trial (see :meth:`app.live.session.LiveSession.start_trial`); a map goes by its folder."""

    kind: Literal["start_trial"] = "start_trial"
    rid: int
    trial_id: int
    duration_s: float
    condition: InstanceOf[Condition]
    clock: InstanceOf[ClockPolicy]


class Close(_Pipe):
    """Stop the worker (after the messages sent before it)."""

    kind: Literal["close"] = "close"


ToWorker = Annotated[InputUpdate | Request | StartTrial | Close, Field(discriminator="kind")]


class Ready(_Pipe):
    kind: Literal["ready"] = "ready"
    port: int  # the worker's viser server, on the loopback


class Failed(_Pipe):
    kind: Literal["failed"] = "failed"
    reason: str  # "<exception type>: <message>"
    robot_unavailable: bool = False  # the robot did not answer (RobotUnavailableError)


class Event(_Pipe):
    """An event of the loop: ``kind`` of the event, its JSON payload."""

    kind: Literal["event"] = "event"
    event: str
    payload: dict[str, Any]


class TrialEnd(_Pipe):
    kind: Literal["trial_end"] = "trial_end"
    summary: InstanceOf[TrialSummary]


class Batch(_Pipe):
    """What the loop reported since the last batch, in order (a sample goes with its trial's
    id), and its status now."""

    kind: Literal["batch"] = "batch"
    items: list[tuple[int, InstanceOf[Sample]] | Event | TrialEnd]
    status: dict[str, Any]


class Reply(_Pipe):
    kind: Literal["reply"] = "reply"
    rid: int
    error: InstanceOf[BaseException] | None = None
    value: Any = None


FromWorker = Annotated[Ready | Failed | Batch | Reply, Field(discriminator="kind")]


class RemoteInputState:
    """The server's side of the worker's :class:`InputState`: the writes an
    :class:`InputChannel` makes, each sent to the worker as its :data:`InputUpdate`."""

    clock = staticmethod(time.monotonic)

    def __init__(self, send: Callable[[Any], None]) -> None:
        self._send = send
        self.closed = False

    def set_input(self, stick: tuple[float, float], presses: dict[str, int], now: float,
                  enable: bool = False) -> None:
        self._send(SetInput(stick=stick, presses=presses, at=now, enable=enable))

    def refuse(self, error: InputError, zero_stick: bool = True) -> None:
        self._send(Refuse(error=_Refusal.of(error), zero_stick=zero_stick))

    def drop(self, warn: InputError | None) -> None:
        self._send(Drop(warning=None if warn is None else _Refusal.of(warn)))

    def set_hidden(self, hidden: bool) -> None:
        self._send(SetHidden(hidden=hidden))

    def set_page(self, page: PageMessage, source: int = 0) -> None:
        self._send(SetPage(page=page, source=source))

    def set_rtt(self, rtt_ms: float) -> None:
        self._send(SetRtt(rtt_ms=rtt_ms))

    def release(self, source: int = 0) -> None:
        self._send(Release(source=source))

    def hand_over(self, source: int = 0) -> None:
        self._send(HandOver(source=source))
