"""Where the loop's samples go: the :class:`SampleSink` protocol, and an adapter to the
storage layer's ``SampleWriter`` (``append(trial_id, Sample)``).

A sample is one control step of a running trial, a dict::

    trial_id  int
    t         float       trial time [s] since its start (pauses excluded)
    stick_x, stick_y      float in [-1, 1]: the stick applied (0 when the input was stale)
    buttons   int         presses applied in this step: bit0 gripper, bit1 reset, bit2 mode
    q         (7,) float  joint positions [rad]
    qdot_cmd  (7,) float  commanded joint velocities [rad/s]
    ee_pos    (3,) float  end-effector position, world frame [m]
    ee_quat   (4,) float  end-effector orientation (w, x, y, z)
    cup_pos   (3,) float  cup position [m];  cup_quat (4,) (w, x, y, z)
    flags     int         bit0 the arm is resetting, bit1 gripper closed, bit2 input stale or page hidden
    gripper_m float       finger opening [m] (demonstration recordings keep it)

The arrays are fresh each step (the sink may keep them). ``append`` is called from
the loop thread at 60 Hz: it must not block (no I/O).
"""

from __future__ import annotations

from typing import Any, Protocol

FLAG_RESETTING, FLAG_GRIPPER_CLOSED, FLAG_STALE_INPUT = 1, 2, 4


class SampleSink(Protocol):
    def append(self, sample: dict[str, Any]) -> None:
        """Take one sample; must return quickly (buffer it, write elsewhere)."""


class TrialWriter(Protocol):
    def append(self, trial_id: int, sample: Any) -> None: ...


class SampleWriterSink:
    """Samples to a writer with ``append(trial_id, Sample)`` (``app.storage.samples``)."""

    def __init__(self, writer: TrialWriter) -> None:
        from app.storage.samples import Sample  # the storage layer, only when it is plugged in

        self._writer, self._sample = writer, Sample

    def append(self, sample: dict[str, Any]) -> None:
        s = sample
        self._writer.append(s["trial_id"], self._sample(
            t=s["t"], stick=(s["stick_x"], s["stick_y"]), buttons=s["buttons"], q=s["q"], qd_cmd=s["qdot_cmd"],
            ee_pos=s["ee_pos"], ee_quat=s["ee_quat"], cup_pos=s["cup_pos"], cup_quat=s["cup_quat"],
            flags=s["flags"]))
