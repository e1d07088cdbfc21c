"""Which live sessions have been abandoned: their page has been gone for too long.

A participant's page holds a WebSocket while they are at a trial or a questionnaire
(the seats of :class:`app.live.control.ControlSeats`). A session with no socket for
``idle_s`` outside a trial is closed, and its worker ends; a running trial whose page
has gone is held by its clock (``app.live.trial``) and closed after ``away_in_trial_s``
(it then ends as aborted and is offered again). A page that comes back in time
resets the count.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass


@dataclass(frozen=True)
class AbandonPolicy:
    """How long a session may go without its page [s]: outside a trial, and in one."""

    idle_s: float = 60.0
    away_in_trial_s: float = 600.0

    def __post_init__(self) -> None:
        if not (self.idle_s > 0 and self.away_in_trial_s > 0):
            raise ValueError(f"the times a session may go without its page must be > 0 s, got {self}")


class PageAbsence:
    """When each participant's page went away (monotonic seconds), and whose session is due."""

    def __init__(self, policy: AbandonPolicy) -> None:
        self.policy = policy
        self._gone_since: dict[int, float] = {}
        self._lock = threading.Lock()

    def due(self, participant_id: int, pages: int, in_trial: bool, now: float) -> float | None:
        """How long the page has been gone [s] if the session is to close now, else None.

        pages: the participant's open sockets now; in_trial: a trial of theirs runs.
        """
        with self._lock:
            if pages > 0:
                self._gone_since.pop(participant_id, None)
                return None
            since = self._gone_since.setdefault(participant_id, now)
        gone = now - since
        limit = self.policy.away_in_trial_s if in_trial else self.policy.idle_s
        return gone if gone >= limit else None

    def forget(self, participant_id: int) -> None:
        """The session is closed: a new one starts its count afresh."""
        with self._lock:
            self._gone_since.pop(participant_id, None)
