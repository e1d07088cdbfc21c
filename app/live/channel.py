"""The input side of a live session: what the network threads store, what the loop reads.

:class:`InputChannel` is one WebSocket connection: :meth:`InputChannel.receive`
parses a frame (see :mod:`app.live.input`), keeps the connection's press
counters and sequence number, and stores the result in the session's
:class:`InputState`; it returns the replies to send. It never touches the
world: the session loop calls :meth:`InputState.take` once per control step.

Several connections may share one state (two tabs on one link): only the
``active`` one moves the robot. An inactive channel answers pings and ignores
everything else without touching the state (not even to refuse a bad frame), so
the other tab cannot stop, move or flood the robot through it.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from app.live.errors import InputError, SessionClosedError
from app.live.input import (
    BUTTONS,
    NO_PRESSES,
    InputMessage,
    PageMessage,
    PingMessage,
    RateLimiter,
    VisibilityMessage,
    parse_message,
    pong,
    press_delta,
    rate_limited_error,
)


@dataclass(frozen=True)
class InputSnapshot:
    """What the loop reads per control step.

    stick: (2,) last accepted axes (zero after a refused message or a closed connection);
    enable: the enabling button is held, as of the same message (False whenever the stick
    is zeroed);
    age_s: time since it was received [s] (inf: never); hidden: the page is hidden;
    presses: button -> presses since the last snapshot; rtt_ms: the client's last
    reported round trip [ms] or None; errors: refused messages since the last snapshot
    (at most the 16 newest) and refused_total, their count since the session started;
    received_at: when the held stick arrived [s, the state's clock] (-inf: never, or
    released), so the loop can tell a new message from a held one; page: the
    connected page's last report of itself (None: no page, or one that never said).
    """

    stick: tuple[float, float]
    age_s: float
    hidden: bool
    presses: dict[str, int]
    rtt_ms: float | None
    errors: tuple[InputError, ...] = ()
    refused_total: int = 0
    dropped_total: int = 0
    received_at: float = -math.inf
    page: PageMessage | None = None
    enable: bool = False


@dataclass
class InputState:
    """Input shared by the connections (writers, any thread) and the loop (reader)."""

    clock: Callable[[], float] = time.monotonic
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _stick: tuple[float, float] = (0.0, 0.0)
    _enable: bool = False  # the enabling button, held with the stick (zeroed with it)
    _received_at: float = -math.inf
    _hidden: bool = False
    _presses: dict[str, int] = field(default_factory=lambda: dict.fromkeys(BUTTONS, 0))
    _rtt_ms: float | None = None
    _page: PageMessage | None = None
    _page_from: int = 0  # the connection whose page it is (0: none)
    _errors: deque[InputError] = field(default_factory=lambda: deque(maxlen=16))
    refused: int = 0
    dropped: int = 0
    closed: bool = False

    def set_input(self, stick: tuple[float, float], presses: dict[str, int], now: float,
                  enable: bool = False) -> None:
        with self._lock:
            self._stick, self._enable, self._received_at = stick, enable, now
            for name, n in presses.items():
                self._presses[name] += n

    def refuse(self, error: InputError, zero_stick: bool = True) -> None:
        """A refused message: never applied; the held stick goes to zero."""
        with self._lock:
            if zero_stick:
                self._stick, self._enable = (0.0, 0.0), False
            self._errors.append(error)
            self.refused += 1

    def drop(self, warn: InputError | None) -> None:
        with self._lock:
            self.dropped += 1
            if warn is not None:
                self._errors.append(warn)

    def set_hidden(self, hidden: bool) -> None:
        with self._lock:
            self._hidden = hidden

    def set_page(self, page: PageMessage, source: int = 0) -> None:
        """The report of the page on connection ``source`` (any id, unique per connection)."""
        with self._lock:
            self._page, self._page_from = page, source

    def set_rtt(self, rtt_ms: float) -> None:
        with self._lock:
            self._rtt_ms = rtt_ms

    def release(self, source: int = 0) -> None:
        """A connection closed: centre the stick; its page is not there any more."""
        with self._lock:
            self._stick, self._enable, self._received_at = (0.0, 0.0), False, -math.inf
            if self._page_from == source:
                self._page, self._page_from = None, 0

    def hand_over(self, source: int = 0) -> None:
        """Another connection takes control from ``source``: centre the stick and forget the
        old page's visibility and report (the robot waits for the new page's input; a report
        the new page sent already stays)."""
        with self._lock:
            self._stick, self._enable, self._received_at, self._hidden = (0.0, 0.0), False, -math.inf, False
            if self._page_from == source:
                self._page, self._page_from = None, 0

    def take(self, now: float) -> InputSnapshot:
        """The input for the control step at ``now`` [s, same clock]; drains presses and errors."""
        with self._lock:
            presses = dict(self._presses)
            for name in self._presses:
                self._presses[name] = 0
            errors = tuple(self._errors)
            self._errors.clear()
            return InputSnapshot(self._stick, now - self._received_at, self._hidden, presses, self._rtt_ms,
                                 errors, self.refused, self.dropped, self._received_at, self._page, self._enable)


class InputTarget(Protocol):
    """What an :class:`InputChannel` writes to: an :class:`InputState`, or a worker's
    stand-in for one (:class:`app.live.pipe.RemoteInputState`), which sends each write on."""

    closed: bool

    def clock(self) -> float: ...
    def set_input(self, stick: tuple[float, float], presses: dict[str, int], now: float,
                  enable: bool = False) -> None: ...
    def refuse(self, error: InputError, zero_stick: bool = True) -> None: ...
    def drop(self, warn: InputError | None) -> None: ...
    def set_hidden(self, hidden: bool) -> None: ...
    def set_page(self, page: PageMessage, source: int = 0) -> None: ...
    def set_rtt(self, rtt_ms: float) -> None: ...
    def release(self, source: int = 0) -> None: ...
    def hand_over(self, source: int = 0) -> None: ...


_CONNECTIONS = itertools.count(1)  # ids of connections, for whose page a report is


class InputChannel:
    """One participant connection. Call :meth:`receive` for each frame (from any single
    thread, e.g. the WebSocket handler) and send back what it returns; :meth:`close`
    when the connection ends."""

    def __init__(self, state: InputTarget, max_messages_per_s: float = 240.0, max_presses: int = 4) -> None:
        self._state = state
        self._limiter = RateLimiter(max_messages_per_s)
        self._max_presses = max_presses
        self._counts = NO_PRESSES
        self._seq = -1
        self._rebase = False  # the next input's counters are the new baseline (control came back)
        self.closed = False
        self.active = True
        self._id = next(_CONNECTIONS)

    def receive(self, raw: str | bytes) -> list[dict[str, Any]]:
        """Handle one frame; returns the replies (pong, error) as JSON-ready dicts.
        SessionClosedError once the session has closed."""
        if self._state.closed:
            raise SessionClosedError("this live session has ended")
        if self.closed:
            raise SessionClosedError("this input connection was closed")
        if not self.active:
            return self._ignored(raw)
        now = self._state.clock()
        verdict = self._limiter.admit(now)
        if verdict != "ok":
            warning = rate_limited_error(self._limiter.rate) if verdict == "warn" else None
            self._state.drop(warning)
            return [warning.to_message()] if warning else []
        try:
            message = parse_message(raw)
            if isinstance(message, InputMessage):
                return self._input(message, now)
        except InputError as error:
            self._state.refuse(error)
            return [error.to_message()]
        if isinstance(message, PingMessage):
            if message.rtt_ms is not None:
                self._state.set_rtt(message.rtt_ms)
            return [pong(message)]
        if isinstance(message, PageMessage):
            self._state.set_page(message, self._id)
            return []
        assert isinstance(message, VisibilityMessage)
        self._state.set_hidden(message.hidden)
        return []

    def _ignored(self, raw: str | bytes) -> list[dict[str, Any]]:
        """An inactive connection: a ping still gets its pong; nothing else is applied."""
        try:
            message = parse_message(raw)
        except InputError:
            return []
        if isinstance(message, InputMessage):
            self._seq = max(self._seq, message.seq)
            self._rebase = True
        return [pong(message)] if isinstance(message, PingMessage) else []

    def deactivate(self) -> None:
        """Another connection takes control: from now on this one's input is ignored."""
        if self.active:
            self.active = False
            if not self.closed:
                self._state.hand_over(self._id)

    def activate(self) -> None:
        """This connection controls again; presses made meanwhile are not applied."""
        if not self.active:
            self.active, self._rebase = True, True

    def _input(self, message: InputMessage, now: float) -> list[dict[str, Any]]:
        if message.seq <= self._seq:
            return []  # older than one already applied
        if self._rebase:
            self._counts, self._rebase = message.buttons, False
        presses = press_delta(self._counts, message.buttons, self._max_presses)
        self._counts, self._seq = message.buttons, message.seq
        self._state.set_input(message.stick, presses, now, message.enable)
        return []

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            if self.active:
                self._state.release(self._id)
