"""How well the participant's page keeps up: its render rate and the share of stale input.

A person on a slow machine sees a stuttering view, and a page whose input arrives
late drives a robot that stops and goes (stale input counts as a centred stick).
Neither shows in the loop's own rate, so the loop reports both to the experimenter:
the render rate the page measures (``page`` messages, :mod:`app.live.input`) and the
share of the last ``window_ticks`` samples whose input was stale. A ``page_warning``
event is recorded when either crosses its limit during a trial (once per crossing,
at most every ``repeat_s``), so the export says which trials a slow page affected.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from app.live.input import PageMessage

RENDER_FPS_WARN = 20.0  # frames/s: below it the view stutters visibly
STALE_SHARE_WARN = 0.05  # share of a window's samples with stale input
MIN_SAMPLES = 120  # 2 s at 60 Hz before a stale share is judged


class PageHealth:
    """Owned by the loop thread; :meth:`stats` may be read from any thread (it reads
    a few numbers, never a half-made state that matters)."""

    def __init__(self, window_ticks: int = 600, repeat_s: float = 30.0) -> None:
        self._stale: deque[bool] = deque(maxlen=window_ticks)
        self._stale_count = 0
        self.render_fps: float | None = None
        self.input_kind: str | None = None
        self.view: bool = False
        self._warned: dict[str, bool] = {"render_fps": False, "stale_input": False}
        self._last_event: dict[str, float] = {"render_fps": -math.inf, "stale_input": -math.inf}
        self._repeat_s = repeat_s

    def trial_started(self) -> None:
        """A new trial: the stale share starts afresh."""
        self._stale.clear()
        self._stale_count = 0

    def sample(self, stale: bool) -> None:
        """One sample of the running trial, stale or not."""
        if len(self._stale) == self._stale.maxlen and self._stale[0]:
            self._stale_count -= 1
        self._stale.append(stale)
        self._stale_count += stale

    @property
    def stale_share(self) -> float | None:
        """Share of the window's samples with stale input; None before MIN_SAMPLES."""
        n = len(self._stale)
        return None if n < MIN_SAMPLES else self._stale_count / n

    def page(self, page: PageMessage | None, now: float, running: bool) -> list[tuple[str, dict[str, Any]]]:
        """Take the page's latest report (None: no page); returns the events to record."""
        self.render_fps = None if page is None else page.render_fps
        self.input_kind = None if page is None else page.input
        self.view = page is not None and page.view
        if not running:
            return []
        events: list[tuple[str, dict[str, Any]]] = []  # called every tick: nothing built unless warned
        fps, share = self.render_fps, self.stale_share
        self._check("render_fps", fps is not None and fps < RENDER_FPS_WARN, fps, RENDER_FPS_WARN, now, events)
        self._check("stale_input", share is not None and share > STALE_SHARE_WARN, share, STALE_SHARE_WARN, now,
                    events)
        return events

    def _check(self, kind: str, bad: bool, value: float | None, limit: float, now: float,
               events: list[tuple[str, dict[str, Any]]]) -> None:
        """A ``page_warning`` into ``events`` when ``kind`` crosses its limit (not sooner than
        ``repeat_s`` after the last one)."""
        if bad and value is not None and not self._warned[kind] and now - self._last_event[kind] >= self._repeat_s:
            self._last_event[kind] = now
            events.append(("page_warning", {"kind": kind, "value": round(float(value), 3), "limit": limit}))
        self._warned[kind] = bad

    def warnings(self) -> list[str]:
        """The limits crossed now: ``render_fps``, ``stale_input``."""
        return [kind for kind, on in self._warned.items() if on]

    def stats(self) -> dict[str, Any]:
        share = self.stale_share
        return {"render_fps": self.render_fps, "stale_share": None if share is None else round(share, 4),
                "page_input": self.input_kind, "page_view": self.view, "page_warnings": self.warnings()}
