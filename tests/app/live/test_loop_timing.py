"""The loop's phase lock to the input and its input-to-frame latency window, without a world;
and both in a running session."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from app.live.latency import LatencyWindow
from app.live.phase import PhaseLock, PhaseLockConfig

PERIOD = 1 / 60


def simulate(lock: PhaseLock | None, client_period: float, ticks: int, phase: float, jitter_s: float = 0.0,
             seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A loop ticking at PERIOD (plus the lock's shifts) and a client sending every
    ``client_period``; returns per tick the wait of the newest input [s] and the tick times."""
    rng = np.random.default_rng(seed)
    arrivals = 1.0 - PERIOD + phase * PERIOD + client_period * np.arange(int(ticks * PERIOD / client_period) + 10)
    arrivals = arrivals + rng.uniform(0, jitter_s, len(arrivals))
    deadline, waits, starts = 1.0, [], []
    for _ in range(ticks):
        start = deadline
        newest = arrivals[np.searchsorted(arrivals, start, side="right") - 1]
        waits.append(start - newest)
        starts.append(start)
        deadline += PERIOD + (lock.shift(float(newest), start) if lock else 0.0)
    return np.array(waits), np.array(starts)


@pytest.mark.parametrize("phase", [0.1, 0.5, 0.95])
def test_the_lock_brings_ticks_to_just_after_the_input(phase):
    free, _ = simulate(None, PERIOD, 600, phase)
    locked, starts = simulate(PhaseLock(PERIOD), PERIOD, 600, phase)
    assert np.median(locked[-120:]) == pytest.approx(PhaseLockConfig().lead_s, abs=0.0005)  # the configured lead
    assert np.ptp(free) < 1e-9  # a free loop keeps whatever phase it started with
    assert np.max(np.abs(np.diff(starts) - PERIOD)) <= 0.005 * PERIOD + 1e-12  # phase moves, rate stays


def test_with_jitter_within_the_lead_almost_no_input_waits_a_whole_period():
    lead = PhaseLockConfig().lead_s
    locked, _ = simulate(PhaseLock(PERIOD), PERIOD, 1200, 0.6, jitter_s=0.002, seed=3)
    tail = locked[-600:]
    assert np.percentile(tail, 50) < lead + 0.002
    assert np.mean(tail > PERIOD / 2) < 0.01  # what would put a p99 above 10 ms


def test_a_client_at_another_rate_is_not_followed():
    lock = PhaseLock(PERIOD)
    _, starts = simulate(lock, 1 / 50, 3000, 0.3)
    rate = (len(starts) - 1) / (starts[-1] - starts[0])
    assert rate == pytest.approx(60.0, rel=0.002)  # the loop keeps its own rate


def test_held_or_missing_input_shifts_nothing():
    lock = PhaseLock(PERIOD)
    assert lock.shift(-math.inf, 5.0) == 0.0
    assert lock.shift(5.0 - 0.010, 5.0) != 0.0
    assert lock.shift(5.0 - 0.010, 5.0 + PERIOD) == 0.0  # the same input again (held)
    assert lock.shift(5.0, 5.0 + 3 * PERIOD) == 0.0  # older than a period


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="period"):
        PhaseLock(0.0)
    with pytest.raises(ValueError, match="phase lock settings"):
        PhaseLock(PERIOD, PhaseLockConfig(lead_s=PERIOD))


def test_the_latency_window_counts_each_input_once():
    w = LatencyWindow(window=100)
    assert w.stats()["input_to_flush_p50_ms"] is None
    for k in range(50):
        w.frame_sent(arrival=k * 1.0, flushed=k * 1.0 + 0.004)
        w.frame_sent(arrival=k * 1.0, flushed=k * 1.0 + 0.020)  # held: the same input again
    w.frame_sent(arrival=-math.inf, flushed=3.0)
    s = w.stats()
    assert s["input_to_flush_n"] == 50
    assert s["input_to_flush_p50_ms"] == pytest.approx(4.0) and s["input_to_flush_p99_ms"] == pytest.approx(4.0)


def test_a_running_session_reports_its_input_to_frame_latency():
    from app.live.conditions import Condition
    from app.live.runtime import SessionRuntime
    from tests.app.live.conftest import StickFeeder

    with SessionRuntime() as rt:
        rt.start_trial(1, 30.0, Condition.mode_switching()).result(5)
        with StickFeeder(rt.open_input(), lambda t: (0.8 * math.cos(3 * t), 0.8 * math.sin(3 * t))):
            time.sleep(3.0)
        stats = rt.stats()
    assert stats["input_to_flush_n"] > 60
    assert 0.0 < stats["input_to_flush_p50_ms"] <= stats["input_to_flush_p99_ms"]
    # phase-locked: the median input waits a few ms, not half a period and more (a loaded machine adds some)
    assert stats["input_to_flush_p50_ms"] < 12.0
