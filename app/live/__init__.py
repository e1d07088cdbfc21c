"""The live session runtime: one simulated world per participant, driven from the
browser's WebSocket input at a fixed rate and shown through its own viser server.

    from app.live import LiveSessions, SessionRuntime, Condition
    sessions = LiveSessions()
    rt = sessions.get_or_create("a-session-key")
    rt.start_trial(trial_id=1, duration_s=120, condition=Condition.mode_switching())
    channel = rt.open_input()                 # per participant WebSocket
    replies = channel.receive(frame_text)     # send these back
    rt.status_message()                       # {"type": "status", "t_left": ..., ...}
"""

from app.live.channel import InputChannel
from app.live.conditions import Condition, ControllerFactory, mode_label
from app.live.errors import (
    ConditionError,
    InputError,
    LiveError,
    SessionClosedError,
    TooManySessionsError,
    TrialError,
)
from app.live.registry import LiveSessions
from app.live.runtime import RuntimeConfig, SessionRuntime
from app.live.sinks import SampleSink
from app.live.trial import TrialSummary

__all__ = [
    "Condition", "ControllerFactory", "InputChannel", "LiveSessions", "RuntimeConfig", "SampleSink",
    "SessionRuntime", "TrialSummary", "mode_label",
    "LiveError", "InputError", "ConditionError", "TrialError", "SessionClosedError", "TooManySessionsError",
]
