"""Which of a participant's connections controls the robot: the newest one.

Two tabs (or a phone and a laptop) may open the same study link. Each WebSocket
connection takes a :class:`Seat`; the newest seat is active and the others are
told so and ignored (:meth:`app.live.channel.InputChannel.deactivate`). When the
active connection closes, the newest remaining one gets control back. Seats are
per participant and thread-safe; ``notify(active)`` is called outside the lock.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

OTHER_TAB = ("This study is open in another tab or window, which now controls the robot. "
             "Close this one, or reload it to take control here.")
BACK_HERE = "This tab controls the robot again."


def control_message(active: bool) -> dict[str, Any]:
    """The message a connection gets when it loses or regains control."""
    return {"type": "control", "active": active, "message": BACK_HERE if active else OTHER_TAB}


@dataclass(eq=False)
class Seat:
    """One connection of participant ``owner``; ``notify(active)`` hears about changes."""

    owner: int
    notify: Callable[[bool], None]
    active: bool = False
    left: bool = field(default=False, repr=False)


class ControlSeats:
    """The seats of every participant; :meth:`join` takes control, :meth:`leave` hands it back."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._seats: dict[int, list[Seat]] = {}

    def join(self, owner: int, notify: Callable[[bool], None]) -> Seat:
        """A new connection of ``owner``: it controls from now on; the one that did is told
        (``notify(False)``). The new seat's own notify is not called: it starts active."""
        seat = Seat(owner, notify, active=True)
        with self._lock:
            seats = self._seats.setdefault(owner, [])
            previous = next((s for s in seats if s.active), None)
            if previous is not None:
                previous.active = False
            seats.append(seat)
        if previous is not None:
            previous.notify(False)
        return seat

    def leave(self, seat: Seat) -> None:
        """The connection closed; if it controlled, the newest remaining one does now."""
        with self._lock:
            if seat.left:
                return
            seat.left = True
            seats = self._seats.get(seat.owner, [])
            if seat in seats:
                seats.remove(seat)
            successor = None
            if seat.active and seats:
                successor = seats[-1]
                successor.active = True
            seat.active = False
            if not seats:
                self._seats.pop(seat.owner, None)
        if successor is not None:
            successor.notify(True)

    def count(self, owner: int) -> int:
        """Open connections of ``owner``."""
        with self._lock:
            return len(self._seats.get(owner, []))
