"""On-page controls of the local viewer: a virtual stick and the task buttons.

GUI callbacks run on viser's threads; they only put a :class:`Request` on a queue.
The viewer loop drains it between control steps and is the only code that touches
the world (docs/design.md section 6; mjlab's viewer acting from its callbacks is the
counter-example). Labels are neutral: nothing names the map in use (single-blind).
"""

from __future__ import annotations

import queue
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import viser

RequestKind = Literal["stick", "gripper", "reset_arm", "reset_scene", "next_mode"]


@dataclass(frozen=True)
class Request:
    """Something the participant asked for; ``stick`` (2,) in [-1, 1] for kind "stick"."""

    kind: RequestKind
    stick: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class Status:
    """What the page shows: the mode (None: the controller has none), subtask -> time [s]
    it was done or None, the gripper, whether the arm is resetting, the trial time [s]."""

    mode: str | None
    subtasks: dict[str, float | None]
    gripper_closed: bool
    resetting: bool
    time_s: float


def status_markdown(status: Status) -> str:
    """The status as Markdown: mode, gripper, time, then one line per subtask."""
    mode = status.mode.replace("_", " ") if status.mode else "—"
    gripper = "closed" if status.gripper_closed else "open"
    resetting = " (resetting the arm)" if status.resetting else ""
    header = [f"**Mode:** {mode}", f"**Gripper:** {gripper}{resetting}", f"**Time:** {int(status.time_s)} s",
              "**Subtasks**"]
    done = [f"- {name}: " + (f"done at {t:.1f} s" if t is not None else "not yet")
            for name, t in status.subtasks.items()]
    return "\n\n".join(header) + "\n\n" + "\n".join(done)


class ControlPanel:
    """The GUI of one viser server. ``drain()`` returns the requests queued since the last
    call, oldest first; ``show()`` updates the status text when it changed."""

    def __init__(self, server: viser.ViserServer, has_modes: bool = True) -> None:
        self._queue: queue.SimpleQueue[Request] = queue.SimpleQueue()
        gui = server.gui
        with gui.add_folder("Stick"):
            self.axes = (gui.add_slider("Axis 1", min=-1.0, max=1.0, step=0.05, initial_value=0.0),
                         gui.add_slider("Axis 2", min=-1.0, max=1.0, step=0.05, initial_value=0.0))
            self.centre = gui.add_button("Centre stick")
        for axis in self.axes:
            axis.on_update(lambda _: self._put(Request("stick", self.stick_value())))
        self.centre.on_click(lambda _: self._centre())
        with gui.add_folder("Robot"):
            self.buttons: dict[RequestKind, viser.GuiButtonHandle] = {
                "gripper": gui.add_button("Open / close gripper"),
                "reset_arm": gui.add_button("Reset arm"),
                "reset_scene": gui.add_button("Reset scene"),
            }
            if has_modes:
                self.buttons["next_mode"] = gui.add_button("Next mode")
        for kind, button in self.buttons.items():
            button.on_click(self._requester(kind))
        self.status = gui.add_markdown("")

    def stick_value(self) -> tuple[float, float]:
        return float(self.axes[0].value), float(self.axes[1].value)

    def _requester(self, kind: RequestKind) -> Callable[[object], None]:
        """A button's callback: queue the request ``kind``."""
        return lambda _: self._put(Request(kind))

    def _put(self, request: Request) -> None:
        self._queue.put(request)

    def _centre(self) -> None:
        for axis in self.axes:  # GUI state only; each slider's callback queues the stick
            # viser's slider has a value setter, but mypy takes the property for read-only
            axis.value = 0.0  # type: ignore[misc]
        self._put(Request("stick", (0.0, 0.0)))

    def drain(self) -> list[Request]:
        out = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def show(self, status: Status) -> None:
        text = status_markdown(status)
        if text != self.status.content:
            self.status.content = text
