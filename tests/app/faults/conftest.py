"""Helpers of the fault tests: protocols with trials of a chosen length, a page pushing the
stick in the background, and polling with a deadline."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from websockets.sync.client import connect

from app.pilot.page_input import BUTTONS, FrameClock, input_frame, page_frame, ws_base
from app.services.protocols import protocol_text


def protocol_file(folder: Path, trial_s: float | None, name: str = "faults",
                  page_needs: tuple[str, ...] = ("view", "input")) -> Path:
    """The short protocol with one training trial of ``trial_s`` [s] per condition (None:
    its own trials), whose trials' clock waits for a page with ``page_needs``."""
    data = yaml.safe_load(protocol_text("short")[1])
    data["name"], data["clock"] = name, {"page_needs": list(page_needs)}
    if trial_s is not None:
        data["trials"] = [{"kind": "training", "duration_s": float(trial_s)}]
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def wait_for(predicate: Callable[[], Any], timeout_s: float, what: str, every_s: float = 0.05) -> Any:
    end = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        assert time.monotonic() < end, f"{what}: not within {timeout_s} s"
        time.sleep(every_s)


class Page:
    """A participant page on the session WebSocket: stick input at 60 Hz from a thread
    (``axes`` and ``buttons`` may be changed meanwhile), every message kept with its arrival
    time [s, monotonic]. Given ``axes``, it sends from the start; otherwise once
    ``sending`` is set."""

    def __init__(self, base_url: str, token: str, axes: list[float] | None = None) -> None:
        self.ws = connect(ws_base(base_url) + f"/ws/session/{token}", open_timeout=30)
        self.axes = list(axes) if axes is not None else [0.0, 0.0]
        self.buttons = dict.fromkeys(BUTTONS, 0)
        self.sending = threading.Event()
        if axes is not None:
            self.sending.set()
        self.messages: list[tuple[float, dict]] = []
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._send, daemon=True),
                         threading.Thread(target=self._read, daemon=True)]
        for t in self._threads:
            t.start()

    def _send(self) -> None:
        clock, seq, frames = FrameClock(60.0), 0, 0
        while not self._stop.is_set():
            if frames % 60 == 0:  # once a second, as the browser's page: its view and pad work
                try:
                    self.ws.send(page_frame())
                except Exception:  # noqa: BLE001 - the socket closed
                    return
            frames += 1
            if self.sending.is_set():
                try:
                    self.ws.send(input_frame(seq, self.axes, self.buttons, t_ms=clock.elapsed() * 1e3))
                except Exception:  # noqa: BLE001 - the socket closed
                    return
                seq += 1
            time.sleep(clock.wait_s())

    def _read(self) -> None:
        try:
            for raw in self.ws:
                self.messages.append((time.monotonic(), json.loads(raw)))
        except Exception:  # noqa: BLE001 - the socket closed
            pass

    def of(self, kind: str, since: float = -1.0) -> list[dict]:
        return [m for t, m in list(self.messages) if m.get("type") == kind and t >= since]

    def close(self) -> None:
        self._stop.set()
        try:
            self.ws.close()
        except Exception:  # noqa: BLE001
            pass
        for t in self._threads:
            t.join(5)
