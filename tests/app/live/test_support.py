"""Small parts of the live runtime: a sample's columns,
the per-thread BLAS setting, the tick timer and the trial clock."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest

from app.live.threads import loaded_openblas, realtime_here, single_thread_blas_here
from app.live.timing import TickTimer
from app.live.trial import TrialClock
from app.sample import SAMPLE_VALUE_COLUMNS, Sample, sample_values


def sample() -> Sample:
    return Sample(t=0.5, stick=(0.25, -1.0), buttons=5, q=np.arange(7.0), qd_cmd=np.ones(7),
                  ee_pos=np.array([0.1, 0.2, 0.3]), ee_quat=np.array([1.0, 0, 0, 0]), cup_pos=np.zeros(3),
                  cup_quat=np.array([0, 1.0, 0, 0]), flags=6, gripper_m=0.04)


def test_a_loop_sample_s_values_land_in_the_columns_named_for_them():
    row = dict(zip(SAMPLE_VALUE_COLUMNS, sample_values(sample()), strict=True))
    assert (row["t"], row["stick_x"], row["stick_y"], row["buttons"], row["flags"]) == (0.5, 0.25, -1.0, 5, 6)
    assert [row[f"q{i}"] for i in range(1, 8)] == list(range(7)) and row["qd_cmd7"] == 1.0
    assert (row["ee_z"], row["ee_qw"], row["cup_qx"]) == (0.3, 1.0, 1.0)


def test_a_sample_of_the_wrong_shape_says_which_field():
    with pytest.raises(ValueError, match="a sample's ee_quat has 4 values; got 3"):
        sample_values(sample()._replace(ee_quat=(1.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="a sample's stick has 2 values; got a float"):
        sample_values(sample()._replace(stick=0.5))


def test_blas_is_made_single_threaded_for_the_calling_thread_only():
    assert np.linalg.solve(np.eye(3), np.ones(3)).sum() == 3  # numpy's OpenBLAS is loaded
    if not loaded_openblas():
        pytest.skip("no OpenBLAS loaded in this process (not Linux, or another BLAS)")
    done = []
    thread = threading.Thread(target=lambda: done.append(single_thread_blas_here()))
    thread.start()
    thread.join()
    assert done[0] >= 1


def test_tick_timer_reports_rate_misses_and_percentiles():
    timer = TickTimer(period_s=0.01, window=100)
    for i in range(100):
        timer.record(start=i * 0.01, duration=0.002 if i % 10 else 0.02, late=i % 10 == 0)
    timer.skip(3)
    stats = timer.stats()
    assert stats.rate_hz == pytest.approx(100.0) and stats.ticks == 100 and stats.missed == 10
    assert stats.skipped == 3 and stats.tick_p50_ms == pytest.approx(2.0) and stats.tick_max_ms == pytest.approx(20)
    assert TickTimer(0.01).stats().rate_hz == 0.0


def test_trial_clock_excludes_pauses():
    clock = TrialClock(10.0, start=100.0)
    assert clock.elapsed(103.0) == 3.0
    clock.pause(103.0)
    assert clock.paused and clock.elapsed(108.0) == 3.0
    clock.resume(108.0)
    assert clock.elapsed(110.0) == 5.0 and clock.left(110.0) == 5.0 and clock.left(200.0) == 0.0
    with pytest.raises(ValueError, match="duration_s must be a positive number of seconds"):
        TrialClock(0, 0.0)


def test_a_loop_thread_asks_for_a_real_time_priority_and_copes_with_a_refusal():
    with pytest.raises(ValueError, match="1 to 99"):
        realtime_here(0)
    result = {}

    def ask() -> None:
        result["granted"] = realtime_here(5, "a test thread")
        result["policy"] = os.sched_getscheduler(0)

    thread = threading.Thread(target=ask)
    thread.start()
    thread.join()
    # granted where the process may (root, CAP_SYS_NICE), refused quietly elsewhere
    assert result["policy"] == (os.SCHED_FIFO if result["granted"] else os.SCHED_OTHER)
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # only the asking thread changed
