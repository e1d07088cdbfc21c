"""Where the loop's samples go: the :class:`SampleSink` protocol. A sample is one control
step of a running trial, an :class:`app.sample.Sample` (the one definition, from the loop
to the ``samples`` table), handed over with its trial's id. The storage layer's
``SampleWriter`` is a sink as it is.

``append`` is called from the loop thread at 60 Hz: it must not block (no I/O). The
arrays are fresh each step (the sink may keep them).
"""

from __future__ import annotations

from typing import Protocol

from app.sample import FLAG_GRIPPER_CLOSED, FLAG_RESETTING, FLAG_STALE_INPUT, Sample

__all__ = ["FLAG_GRIPPER_CLOSED", "FLAG_RESETTING", "FLAG_STALE_INPUT", "Sample", "SampleSink"]


class SampleSink(Protocol):
    def append(self, trial_id: int, sample: Sample) -> None:
        """Take one sample of trial ``trial_id``; must return quickly (buffer it, write elsewhere)."""
