"""Everything a running server holds, built once at start and kept on ``app.state.ctx``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from app.config import Settings
from app.db import Database
from app.db.server_presence import ServerPresence
from app.services.conditions import StudyConditions
from app.services.demos import DemoSession, DemoStore
from app.services.flow import Flow
from app.services.jobs import TrainingJobs
from app.services.left_behind import LeftBehindSweep
from app.services.login_throttle import LoginThrottle
from app.services.replays import ReplayHub

if TYPE_CHECKING:
    from app.services.live import LiveHub


@dataclass
class ServerContext:
    settings: Settings
    db: Database
    flow: Flow
    conditions: StudyConditions
    live: LiveHub
    study_id: int  # the study new participants join by default
    demo_store: DemoStore
    presence: ServerPresence  # this server's lock, so servers sharing the database leave its trials alone
    sweep: LeftBehindSweep  # interrupts the trials of servers that stopped
    jobs: TrainingJobs = field(default_factory=TrainingJobs)
    login_throttle: LoginThrottle = field(default_factory=LoginThrottle)  # failed logins, in memory
    demos: DemoSession | None = None  # the experimenter's recording session, opened on demand
    replays: ReplayHub = field(default_factory=ReplayHub)  # the experimenter's trial replays
