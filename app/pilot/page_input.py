"""What a participant's page sends, and when: shared by the scripted participant, the
load test's pages and the tests.

:func:`input_frame` and :func:`page_frame` write the session WebSocket's ``input`` and
``page`` messages as the page does; :class:`FrameClock` sends on absolute deadlines at the
display's rate; :func:`ws_base` gives the WebSocket origin of an http(s) base URL.
More: docs/design.md, "app/pilot/page_input.py".
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from urllib.parse import urlsplit

from app.live.input import BUTTONS

__all__ = ["BUTTONS", "FrameClock", "input_frame", "page_frame", "ws_base"]


def input_frame(seq: int, axes: Sequence[float] = (0.0, 0.0), buttons: Mapping[str, int] | None = None,
                t_ms: float = 1000.0, enable: bool = False) -> str:
    """The JSON text of one input message: ``seq`` increasing per connection, ``t_ms`` the
    page's clock [ms], ``buttons`` press counters (missing ones are 0), ``enable`` the
    enabling button held (a real robot moves only then)."""
    counts = {name: int((buttons or {}).get(name, 0)) for name in BUTTONS}
    return json.dumps({"type": "input", "seq": int(seq), "t": float(t_ms),
                       "axes": [float(a) for a in axes], "buttons": counts, "enable": bool(enable)})


def page_frame(view: bool = True, input_kind: str = "gamepad", render_fps: float | None = None) -> str:
    """The JSON text of one ``page`` message (see :mod:`app.live.input`)."""
    return json.dumps({"type": "page", "view": bool(view), "input": input_kind, "render_fps": render_fps})


class FrameClock:
    """Absolute send deadlines at ``rate_hz``: ``wait_s()`` after each send says how long
    to sleep until the next one (time.monotonic)."""

    def __init__(self, rate_hz: float = 60.0, start: float | None = None) -> None:
        self.period = 1.0 / rate_hz
        self.start = time.monotonic() if start is None else start
        self._next = self.start

    def elapsed(self) -> float:
        """Seconds since the clock started."""
        return time.monotonic() - self.start

    def wait_s(self) -> float:
        self._next += self.period
        now = time.monotonic()
        if now - self._next > self.period:  # more than a period behind: keep the rate, skip the backlog
            self._next = now
        return max(0.0, self._next - now)


def ws_base(base_url: str) -> str:
    """``http://host:port/`` -> ``ws://host:port`` (https -> wss)."""
    parts = urlsplit(base_url)
    return parts._replace(scheme="wss" if parts.scheme == "https" else "ws").geturl().rstrip("/")
