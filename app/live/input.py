"""The participant's WebSocket messages: parsing and validation, as pure functions.

Client -> server, one JSON object per text (or UTF-8 binary) frame of at most
:data:`MAX_FRAME_BYTES`::

    {"type": "input", "seq": 17, "t": 12345.6, "axes": [0.5, -0.25],
     "buttons": {"gripper": 3, "reset": 0, "mode": 1}}
    {"type": "ping", "t": 12345.6, "rtt_ms": 18.5}        # rtt_ms optional
    {"type": "visibility", "hidden": true}
    {"type": "page", "view": true, "input": "gamepad", "render_fps": 24.5}

- ``seq``: integer in [0, 2**53], increasing within a connection (older ones are ignored);
- ``t``: the client's clock [ms] (``performance.now()``), echoed in the pong;
- ``axes``: the stick (2,), after the client's deadzone; finite values outside
  [-1, 1] are clamped;
- ``buttons``: **press counters**, not states: how many times each button was
  pressed since this WebSocket connection opened (the client starts them at 0
  on every new connection). The server applies the difference to the last
  accepted message, so a press is never lost with a dropped message and never
  repeated when the same counters are sent again; a counter may not decrease;
- ``rtt_ms``: the round trip the client measured with its previous ping [ms], in
  [0, 60000]; shown to the experimenter as the session's latency;
- ``page``: what the participant can use: ``view`` the 3-D view shows the session's
  scene, ``input`` the controller in use (``gamepad``: a pad is seen; ``keyboard``:
  keys were used; ``none``: neither, e.g. a pad lost or not yet pressed), and
  ``render_fps`` the view's frame rate [frames/s] or null. Sent when it changes
  and about once a second; a trial's clock waits for (and, by the protocol, pauses
  without) a page that shows the view and has input.

The client sends an input message 60 times a second on the page's own timer (never on
animation frames, which a slow renderer delays): input older than 250 ms counts as a
centred stick.

Server -> client: ``{"type": "pong", "t": <the ping's t>}``; ``{"type": "error",
"code": ..., "message": ...}`` for a refused message (see :class:`InputError`;
codes: ``too_large``, ``bad_encoding``, ``bad_json``, ``not_object``,
``bad_type``, ``missing_field``, ``unknown_field``, ``bad_field``,
``bad_counter``, ``rate_limited``); and the runtime's status messages.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from typing import Any, Literal

from app.live.errors import InputError

MAX_FRAME_BYTES = 4096  # a larger frame is refused unread
MAX_SEQ = 2 ** 53  # the largest integer a JavaScript number holds exactly
MAX_CLIENT_MS = 1e15  # client clock values [ms]
MAX_RTT_MS = 60_000.0
MAX_COUNT = 2 ** 31 - 1
BUTTONS = ("gripper", "reset", "mode")
#: bit of each button in a sample's ``buttons`` mask (a press applied in that control step)
BUTTON_BITS = {"gripper": 1, "reset": 2, "mode": 4}

_FIELDS = {
    "input": ({"type", "seq", "t", "axes", "buttons"}, set()),
    "ping": ({"type", "t"}, {"rtt_ms"}),
    "visibility": ({"type", "hidden"}, set()),
    "page": ({"type", "view", "input"}, {"render_fps"}),
}
INPUT_KINDS = ("gamepad", "keyboard", "none")
MAX_RENDER_FPS = 1000.0


@dataclass(frozen=True)
class ButtonCounts:
    """Press counters of one input message (each an int in [0, 2**31 - 1])."""

    gripper: int = 0
    reset: int = 0
    mode: int = 0


@dataclass(frozen=True)
class InputMessage:
    seq: int
    t: float  # client clock [ms]
    axes: tuple[float, float]  # (2,) in [-1, 1] after clamping
    buttons: ButtonCounts
    clamped: bool = False  # some axis was outside [-1, 1]


@dataclass(frozen=True)
class PingMessage:
    t: float  # client clock [ms]
    rtt_ms: float | None = None  # the client's last measured round trip [ms]


@dataclass(frozen=True)
class VisibilityMessage:
    hidden: bool


@dataclass(frozen=True)
class PageMessage:
    """What the page reports of itself (see the module docstring)."""

    view: bool  # the 3-D view shows the session's scene
    input: str  # one of INPUT_KINDS
    render_fps: float | None = None  # the view's frames per second


ClientMessage = InputMessage | PingMessage | VisibilityMessage | PageMessage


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


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_finite_number(value: Any) -> bool:
    """A number (not a bool) that is finite; an int of any size counts (math.isfinite would
    overflow on one past a double's range)."""
    return _is_number(value) and (isinstance(value, int) or math.isfinite(value))


def finite_number(value: Any, where: str, lo: float, hi: float) -> float:
    """``value`` as a float if it is a finite number (not a bool) in [lo, hi]."""
    if not _is_finite_number(value) or not lo <= value <= hi:
        raise InputError("bad_field", f"{where} must be a finite number in [{lo:g}, {hi:g}]")
    return float(value)


def integer(value: Any, where: str, hi: int) -> int:
    """``value`` if it is an integer (not a bool, not 1.0) in [0, hi]."""
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= hi:
        raise InputError("bad_field", f"{where} must be an integer in [0, {hi}]")
    return value


def parse_axes(value: Any) -> tuple[tuple[float, float], bool]:
    """(2,) stick clamped to [-1, 1], and whether clamping changed it."""
    if not isinstance(value, list) or len(value) != 2:
        raise InputError("bad_field", "axes must be a list of 2 numbers")
    out = []
    for i, v in enumerate(value):
        if not _is_finite_number(v):
            raise InputError("bad_field", f"axes[{i}] must be a finite number in [-1, 1]")
        out.append(float(min(max(v, -1.0), 1.0)))  # clamped before float(): a huge int never overflows
    return (out[0], out[1]), any(o != v for o, v in zip(out, value))


def parse_buttons(value: Any) -> ButtonCounts:
    if not isinstance(value, dict):
        raise InputError("bad_field", "buttons must be an object of press counters "
                                      '{"gripper": int, "reset": int, "mode": int}')
    unknown = sorted(set(value) - set(BUTTONS))
    if unknown:
        raise InputError("unknown_field", f"buttons.{unknown[0]} is not a button; buttons are "
                                          + ", ".join(BUTTONS))
    counts = {}
    for name in BUTTONS:
        if name not in value:
            raise InputError("missing_field", f"buttons.{name} is missing")
        counts[name] = integer(value[name], f"buttons.{name}", MAX_COUNT)
    return ButtonCounts(**counts)


def _check_fields(obj: dict[str, Any], kind: str) -> None:
    required, optional = _FIELDS[kind]
    for name in sorted(required):
        if name not in obj:
            raise InputError("missing_field", f"{kind} message: {name} is missing")
    extra = sorted(set(obj) - required - optional)
    if extra:
        raise InputError("unknown_field", f"{kind} message: unknown field {extra[0]!r}")


def parse_message(raw: str | bytes) -> ClientMessage:
    """One client frame as a message; :class:`InputError` says what is wrong and where."""
    obj = decode_frame(raw)
    if not isinstance(obj, dict):
        raise InputError("not_object", f"message must be a JSON object, got {type(obj).__name__}")
    kind = obj.get("type")
    if not isinstance(kind, str) or kind not in _FIELDS:
        known = ", ".join(_FIELDS)
        shown = repr(kind)[:40] if kind is not None else "missing"
        raise InputError("bad_type", f"type must be one of {known}; got {shown}")
    _check_fields(obj, kind)
    if kind == "input":
        axes, clamped = parse_axes(obj["axes"])
        return InputMessage(seq=integer(obj["seq"], "seq", MAX_SEQ),
                            t=finite_number(obj["t"], "t", 0.0, MAX_CLIENT_MS),
                            axes=axes, buttons=parse_buttons(obj["buttons"]), clamped=clamped)
    if kind == "ping":
        rtt = obj.get("rtt_ms")
        return PingMessage(t=finite_number(obj["t"], "t", 0.0, MAX_CLIENT_MS),
                           rtt_ms=None if rtt is None else finite_number(rtt, "rtt_ms", 0.0, MAX_RTT_MS))
    if kind == "page":
        return parse_page(obj)
    hidden = obj["hidden"]
    if not isinstance(hidden, bool):
        raise InputError("bad_field", "hidden must be true or false")
    return VisibilityMessage(hidden=hidden)


def parse_page(obj: dict[str, Any]) -> PageMessage:
    """A ``page`` message's fields, checked."""
    if not isinstance(obj["view"], bool):
        raise InputError("bad_field", "view must be true or false")
    kind = obj["input"]
    if not isinstance(kind, str) or kind not in INPUT_KINDS:
        raise InputError("bad_field", "input must be one of " + ", ".join(INPUT_KINDS))
    fps = obj.get("render_fps")
    return PageMessage(view=obj["view"], input=kind,
                       render_fps=None if fps is None else finite_number(fps, "render_fps", 0.0, MAX_RENDER_FPS))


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
