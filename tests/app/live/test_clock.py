"""The manual clock that stepped runtimes run on: steps add up without drift."""

from __future__ import annotations

import pytest

from app.live.clock import ManualClock


def test_steps_of_a_control_period_add_up_to_a_second_never_less():
    clock = ManualClock(start_s=1000.0)
    for _ in range(60):
        clock.advance(1 / 60)
    assert 1.0 <= clock.now() - 1000.0 < 1.0 + 1e-7
    assert clock.advance(0.0) == clock.now()


def test_a_clock_only_moves_forward():
    clock = ManualClock()
    for bad in (-1e-3, float("nan")):
        with pytest.raises(ValueError, match="only moves forward"):
            clock.advance(bad)
    assert clock.now() == 1000.0
