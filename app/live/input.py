"""The participant's WebSocket messages: pydantic models (one union on ``type``, unknown
fields refused, numbers finite), parsed once here at the edge, and the pure rules on them.

Client to server: ``input`` (``seq``, ``t``, ``axes`` and ``buttons`` as press counters, so
a press is never lost or repeated, and ``enable``, the enabling button held), ``ping``,
``visibility`` and ``page`` (what the participant can use; a trial's clock waits for it).
Server to client: ``pong``, ``error`` with a code for a refused message, and the runtime's
status messages.
The frames, their fields and the error codes: docs/design.md, "app/live/input.py".
"""

from __future__ import annotations

import json
import sys
from typing import Annotated, Any, Literal

from pydantic import (
    AllowInfNan,
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    StrictBool,
    StrictInt,
    TypeAdapter,
    ValidationError,
)
from pydantic_core import ErrorDetails

from app.live.errors import InputError

MAX_FRAME_BYTES = 4096  # a larger frame is refused unread
MAX_SEQ = 2 ** 53  # the largest integer a JavaScript number holds exactly
MAX_CLIENT_MS = 1e15  # client clock values [ms]
MAX_RTT_MS = 60_000.0
MAX_COUNT = 2 ** 31 - 1
MAX_RENDER_FPS = 1000.0
BUTTONS = ("gripper", "reset", "mode")
#: bit of each button in a sample's ``buttons`` mask (a press applied in that control step)
BUTTON_BITS = {"gripper": 1, "reset": 2, "mode": 4}
InputKind = Literal["gamepad", "keyboard", "none"]
INPUT_KINDS: tuple[InputKind, ...] = ("gamepad", "keyboard", "none")
#: the ``type`` of each client message, in the order an error lists them
MESSAGE_TYPES = ("input", "ping", "visibility", "page")

# a JSON number that is finite (an int is taken, a bool is not); bounds per field
Finite = Annotated[float, Strict(), AllowInfNan(False)]
Count = Annotated[StrictInt, Field(ge=0, le=MAX_COUNT)]
ClientMs = Annotated[Finite, Field(ge=0.0, le=MAX_CLIENT_MS)]


class _Message(BaseModel):
    """Base of the messages: immutable, an unknown field is an error."""

    model_config = ConfigDict(frozen=True, extra="forbid")


class ButtonCounts(_Message):
    """Press counters of one input message (each an int in [0, 2**31 - 1])."""

    gripper: Count
    reset: Count
    mode: Count


NO_PRESSES = ButtonCounts(gripper=0, reset=0, mode=0)


class InputMessage(_Message):
    """The stick and the press counters, 60 times a second."""

    type: Literal["input"] = "input"
    seq: Annotated[StrictInt, Field(ge=0, le=MAX_SEQ)]
    t: ClientMs  # client clock [ms]
    axes: tuple[Finite, Finite]  # (2,) as sent: finite, perhaps outside [-1, 1] (see stick)
    buttons: ButtonCounts
    #: the enabling button is held: on a real robot the arm moves only while it is (a page
    #: that has no such button leaves it out; the simulated world ignores it)
    enable: StrictBool = False

    @property
    def stick(self) -> tuple[float, float]:
        """(2,) the axes clamped to [-1, 1]: what moves the robot. (A property, not a
        validator: it costs nothing when unused, and a validator doubled the parse.)"""
        x, y = self.axes
        return min(max(x, -1.0), 1.0), min(max(y, -1.0), 1.0)

    @property
    def clamped(self) -> bool:
        """Some axis was outside [-1, 1]."""
        return self.stick != self.axes


class PingMessage(_Message):
    type: Literal["ping"] = "ping"
    t: ClientMs  # client clock [ms]
    rtt_ms: Annotated[Finite, Field(ge=0.0, le=MAX_RTT_MS)] | None = None  # the client's last round trip [ms]


class VisibilityMessage(_Message):
    type: Literal["visibility"] = "visibility"
    hidden: StrictBool


class PageMessage(_Message):
    """What the page reports of itself (see the module docstring)."""

    type: Literal["page"] = "page"
    view: StrictBool  # the 3-D view shows the session's scene
    input: InputKind
    render_fps: Annotated[Finite, Field(ge=0.0, le=MAX_RENDER_FPS)] | None = None  # the view's frames/s


ClientMessage = Annotated[InputMessage | PingMessage | VisibilityMessage | PageMessage, Field(discriminator="type")]
_CLIENT_MESSAGE: TypeAdapter[InputMessage | PingMessage | VisibilityMessage | PageMessage] = TypeAdapter(ClientMessage)

_INTEGER = "must be an integer in [0, {hi}]"
_FINITE = "must be a finite number in [{lo:g}, {hi:g}]"
#: what a field must be, said in the error for a bad value: field path -> rule
_RULES = {
    "seq": _INTEGER.format(hi=MAX_SEQ),
    "t": _FINITE.format(lo=0.0, hi=MAX_CLIENT_MS),
    "axes": "must be a list of 2 numbers",
    "axes[]": _FINITE.format(lo=-1.0, hi=1.0),
    "buttons": 'must be an object of press counters {"gripper": int, "reset": int, "mode": int}',
    "buttons.": _INTEGER.format(hi=MAX_COUNT),
    "rtt_ms": _FINITE.format(lo=0.0, hi=MAX_RTT_MS),
    "render_fps": _FINITE.format(lo=0.0, hi=MAX_RENDER_FPS),
    "hidden": "must be true or false",
    "enable": "must be true or false",
    "view": "must be true or false",
    "input": "must be one of " + ", ".join(INPUT_KINDS),
}
_LIST_LENGTH = {"missing", "too_short", "too_long", "tuple_type"}  # a list with a wrong number of items


def _refuse_constant(name: str) -> Any:
    raise InputError("bad_json", f"{name} is not allowed: numbers must be finite")

#: digits of the largest integer a double holds (about 1.8e308); a longer literal is past it
_MAX_INT_DIGITS = len(str(int(sys.float_info.max)))


def _parse_int(literal: str) -> int:
    """An integer literal of a frame; one past the range of a double is refused like
    Infinity, since no client number can hold it (and float() of it would overflow)."""
    digits = literal.lstrip("-")
    if len(digits) > _MAX_INT_DIGITS or int(digits) > sys.float_info.max:
        sign = "-" if literal.startswith("-") else ""
        shown = literal if len(digits) <= 24 else f"{sign}{digits[:12]}... ({len(digits)} digits)"
        raise InputError("bad_json", f"the integer {shown} is too large: numbers must be finite "
                                     "doubles (at most about 1.8e308)")
    return int(literal)


def decode_frame(raw: str | bytes) -> Any:
    """The JSON value of a frame; InputError for an oversized frame, bad UTF-8, bad JSON,
    NaN or Infinity literals, an integer past the range of a double, or nesting too deep
    to parse."""
    if len(raw) > MAX_FRAME_BYTES:
        raise InputError("too_large", f"message too large: more than {MAX_FRAME_BYTES} bytes")
    if isinstance(raw, (bytes, bytearray, memoryview)):
        try:
            text = bytes(raw).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError("bad_encoding", f"binary message is not UTF-8 text (byte {exc.start})") from None
    elif isinstance(raw, str):
        if len(raw.encode("utf-8", errors="surrogatepass")) > MAX_FRAME_BYTES:
            raise InputError("too_large", f"message too large: more than {MAX_FRAME_BYTES} bytes")
        text = raw
    else:
        raise InputError("bad_encoding", f"message must be text or bytes, got {type(raw).__name__}")
    try:
        return json.loads(text, parse_constant=_refuse_constant, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise InputError("bad_json", f"not valid JSON: {exc.msg} at character {exc.pos}") from None
    except RecursionError:
        raise InputError("bad_json", "not valid JSON: nested too deeply") from None


def _where(loc: tuple[int | str, ...]) -> tuple[str, str]:
    """A pydantic error location as the field path a client reads (``buttons.reset``,
    ``axes[1]``) and the key of its rule in :data:`_RULES`."""
    if loc[0] == "axes" and len(loc) > 1:
        return f"axes[{loc[1]}]", "axes[]"
    if loc[0] == "buttons" and len(loc) > 1:
        return f"buttons.{loc[1]}", "buttons."
    return str(loc[0]), str(loc[0])


def _input_error(kind: str, errors: list[ErrorDetails]) -> InputError:
    """The first problem a client should fix, as the error it is sent: a missing field,
    then an unknown one, then a bad value, each naming the field."""
    def rank(e: ErrorDetails) -> int:
        return {"missing": 0, "extra_forbidden": 1}.get(e["type"], 2) if len(e["loc"]) == 2 else 3

    error = min(errors, key=rank)  # min keeps pydantic's (the fields') order among equals
    loc = error["loc"][1:]  # after the message's type, the discriminator's tag
    where, rule = _where(loc)
    if rule == "axes[]" and error["type"] in _LIST_LENGTH:  # too few or many items, not one bad
        return InputError("bad_field", f"axes {_RULES['axes']}")
    if error["type"] == "extra_forbidden":
        if rule == "buttons.":
            return InputError("unknown_field", f"{where} is not a button; buttons are " + ", ".join(BUTTONS))
        return InputError("unknown_field", f"{kind} message: unknown field {where!r}")
    if error["type"] == "missing":
        return InputError("missing_field", f"{where} is missing" if rule == "buttons." else
                          f"{kind} message: {where} is missing")
    return InputError("bad_field", f"{where} {_RULES[rule]}")


def parse_message(raw: str | bytes) -> InputMessage | PingMessage | VisibilityMessage | PageMessage:
    """One client frame as a message; :class:`InputError` says what is wrong and where."""
    obj = decode_frame(raw)
    if not isinstance(obj, dict):
        raise InputError("not_object", f"message must be a JSON object, got {type(obj).__name__}")
    kind = obj.get("type")
    if not isinstance(kind, str) or kind not in MESSAGE_TYPES:
        shown = repr(kind)[:40] if kind is not None else "missing"
        raise InputError("bad_type", f"type must be one of {', '.join(MESSAGE_TYPES)}; got {shown}")
    try:
        return _CLIENT_MESSAGE.validate_python(obj)
    except ValidationError as exc:
        raise _input_error(kind, exc.errors(include_url=False, include_input=False)) from None


def press_delta(previous: ButtonCounts, current: ButtonCounts, cap: int = 4) -> dict[str, int]:
    """Presses per button between two accepted messages of a connection, each at most
    ``cap``; InputError if a counter went down."""
    out = {}
    for name in BUTTONS:
        before, now = getattr(previous, name), getattr(current, name)
        if now < before:
            raise InputError("bad_counter", f"buttons.{name} went down from {before} to {now}: "
                                            "press counters only increase within a connection")
        out[name] = min(now - before, cap)
    return out


def pong(message: PingMessage) -> dict[str, Any]:
    """The reply to a ping: its client time echoed."""
    return {"type": "pong", "t": message.t}


class RateLimiter:
    """Token bucket against floods: ``rate`` messages per second sustained, bursts of
    ``burst``. :meth:`admit` says ``"ok"``, ``"warn"`` (dropped, the first drop of a
    flood: tell the client once) or ``"drop"`` (dropped silently)."""

    def __init__(self, rate: float = 240.0, burst: float | None = None) -> None:
        if rate <= 0:
            raise ValueError(f"rate must be positive, got {rate}")
        self.rate = float(rate)
        self.burst = float(burst if burst is not None else rate)
        self._tokens = self.burst
        self._last: float | None = None
        self._flooding = False
        self.dropped = 0

    def admit(self, now: float) -> Literal["ok", "warn", "drop"]:
        """``now``: a monotonic clock [s]."""
        if self._last is not None:
            self._tokens = min(self.burst, self._tokens + (now - self._last) * self.rate)
        self._last = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            self._flooding = False
            return "ok"
        self.dropped += 1
        if self._flooding:
            return "drop"
        self._flooding = True
        return "warn"


def rate_limited_error(rate: float) -> InputError:
    return InputError("rate_limited", f"more than {rate:g} messages per second: excess messages "
                                      "are dropped until the rate falls")
