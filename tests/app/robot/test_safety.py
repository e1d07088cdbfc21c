"""The safety rules alone: joint speed, the workspace box, the limits' own checks."""

from __future__ import annotations

import numpy as np
import pytest

from app.robot.safety import SafetyLimits, inside, limit_joint_velocity, velocity_caps, workspace_factor

LOWER, UPPER = np.array([0.0, -0.5, 0.0]), np.array([1.0, 0.5, 1.0])


def test_a_fast_command_is_scaled_to_the_limit_with_its_direction_kept():
    v = np.array([0.9, -0.3, 0, 0, 0, 0, 0.6])
    out = limit_joint_velocity(v, 0.3)
    assert np.max(np.abs(out)) == pytest.approx(0.3)
    np.testing.assert_allclose(out / np.linalg.norm(out), v / np.linalg.norm(v))
    slow = np.full(7, 0.1)
    np.testing.assert_array_equal(limit_joint_velocity(slow, 0.3), slow)


def test_each_joint_keeps_to_its_own_cap():
    caps = np.array([0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3])
    out = limit_joint_velocity(np.array([0.3, 0.3, 0, 0, 0, 0, 0]), caps)
    np.testing.assert_allclose(out[:2], [0.2, 0.2])  # joint 1 at its cap, the direction kept


def test_the_caps_leave_room_for_the_generator_overshoot():
    caps = velocity_caps(0.3, np.full(7, 7.5), np.full(7, 750.0))
    np.testing.assert_allclose(caps, 0.3 - 7.5 ** 2 / 1500)
    assert np.all(velocity_caps(0.3, np.full(7, 20.0), np.full(7, 100.0)) == 0.15)  # at least half


def test_the_box_slows_motion_toward_a_face_and_stops_it_there():
    toward_top = np.array([0.0, 0.0, 0.2])
    assert workspace_factor(np.array([0.5, 0.0, 0.5]), toward_top, LOWER, UPPER, 0.1) == 1.0
    assert workspace_factor(np.array([0.5, 0.0, 0.95]), toward_top, LOWER, UPPER, 0.1) == pytest.approx(0.5)
    assert workspace_factor(np.array([0.5, 0.0, 1.0]), toward_top, LOWER, UPPER, 0.1) == 0.0
    assert workspace_factor(np.array([0.5, 0.0, 1.05]), toward_top, LOWER, UPPER, 0.1) == 0.0  # outside


def test_moving_back_in_or_along_a_face_is_never_slowed():
    at_top = np.array([0.5, 0.0, 1.0])
    assert workspace_factor(at_top, np.array([0.0, 0.0, -0.2]), LOWER, UPPER, 0.1) == 1.0
    assert workspace_factor(np.array([0.5, 0.0, 1.2]), np.array([0.0, 0.0, -0.2]), LOWER, UPPER, 0.1) == 1.0
    assert workspace_factor(at_top, np.array([0.2, 0.0, 0.0]), LOWER, UPPER, 0.1) == 1.0


def test_the_nearest_face_approached_decides():
    corner = np.array([0.97, 0.45, 0.5])  # 3 cm from x's face, 5 cm from y's
    assert workspace_factor(corner, np.array([0.1, 0.1, 0.0]), LOWER, UPPER, 0.1) == pytest.approx(0.3)


def test_inside_counts_the_faces():
    assert inside(np.array([1.0, 0.5, 0.0]), LOWER, UPPER)
    assert not inside(np.array([1.001, 0.0, 0.5]), LOWER, UPPER)


@pytest.mark.parametrize("kwargs, word", [
    ({"max_joint_velocity": 0.0}, "max_joint_velocity"),
    ({"acceleration_factor": 1.5}, "acceleration_factor"),
    ({"stop_jerk_factor": 0.0}, "stop_jerk_factor"),
    ({"workspace_lower": (0.5, 0.0, 0.0), "workspace_upper": (0.4, 1.0, 1.0)}, "lower < upper"),
    ({"slow_margin_m": -0.1}, "slow_margin_m"),
    ({"hold_s": 2.0}, "hold_s"),
])
def test_bad_limits_are_refused_with_what_is_wrong(kwargs, word):
    with pytest.raises(ValueError, match=word):
        SafetyLimits(**kwargs)
