"""The scripted participant's stick, from what the page shows: the local linear model, the
mode choice under mode switching, via-points by forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from app.pilot.steering import LocalLinearModel, ViaPoint, ViaPointSteering, hand_via_points
from app.sim.viewer.wire import PoseTable


def view(hand: np.ndarray, t: float) -> PoseTable:
    return PoseTable({"/world/hand": np.asarray(hand, float)}, {"/world/hand": np.array([1.0, 0, 0, 0])}, t)


def test_the_local_linear_model_learns_what_the_stick_does():
    rng = np.random.default_rng(0)
    J = np.array([[0.1, -0.05], [0.0, 0.12], [0.03, 0.02]])
    model = LocalLinearModel()
    for _ in range(200):
        a = rng.uniform(-1, 1, 2)
        model.update(a, J @ a + rng.normal(0, 1e-4, 3))
    np.testing.assert_allclose(model.J, J, atol=2e-3)
    want = J @ np.array([0.5, -0.4])
    np.testing.assert_allclose(model.stick_toward(want), [0.5, -0.4], atol=0.05)


def test_under_mode_switching_it_picks_the_mode_toward_the_via_point():
    target = np.array([0.5, 0.0, 0.2])
    s = ViaPointSteering([ViaPoint(target, False), ViaPoint(target + 0.1, True)], tolerance_m=0.01)
    hand = np.array([0.5, 0.0, 0.6])  # straight above: only z is off
    c = s.act(0.0, {"mode": "translate XY"}, view(hand, 0.0))
    assert c.presses == {"mode": 1} and c.axes == (0.0, 0.0)  # XY cannot get there: next mode
    assert s.act(0.1, {"mode": "translate XY"}, view(hand, 0.1)).presses == {}  # waits for the page to show it
    c = s.act(0.5, {"mode": "translate XZ"}, view(hand, 0.5))
    assert c.presses == {} and c.axes[1] == -1.0 and c.axes[0] == 0.0  # down, at full deflection
    c = s.act(0.6, {"mode": "translate XZ"}, view(target + 0.002, 0.6))  # reached: on to the next
    assert s.index == 1 and s.reached == 1


def test_the_gripper_is_pressed_where_the_demonstration_closed_it():
    a, b = np.zeros(3), np.array([0.0, 0.0, 0.1])
    s = ViaPointSteering([ViaPoint(a, True), ViaPoint(b, True)], tolerance_m=0.01)
    assert s.act(0.0, {"mode": None}, view(a, 0.0)).presses == {"gripper": 1}
    assert s.act(0.1, {"mode": None}, view(a, 0.1)).presses == {}  # already closed


def test_without_a_view_it_holds_the_stick():
    s = ViaPointSteering([ViaPoint(np.zeros(3), False)])
    assert s.act(0.0, {}, None).axes == (0.0, 0.0)


def test_via_points_are_hand_positions_of_the_demonstration():
    from app.sim.world import World

    world = World()
    q = np.repeat(world.home[None], 30, 0)
    q[15:, 0] += 0.3
    gripper = np.full(30, 0.08)
    gripper[20:] = 0.05
    points = hand_via_points(q, gripper, every=10, model=world.model)
    home_hand = world.body_pose("hand")[0]
    np.testing.assert_allclose(points[0].hand, home_hand, atol=1e-6)  # sample 10: still at home
    assert not points[0].gripper_closed and points[-1].gripper_closed
    assert any(np.linalg.norm(p.hand - home_hand) > 0.05 for p in points)  # joint 1 turned the hand


def test_no_via_points_is_an_error():
    with pytest.raises(ValueError, match="no via-points"):
        ViaPointSteering([])


def quat_about(axis: int, angle: float) -> np.ndarray:
    q = np.zeros(4)
    q[0], q[1 + axis] = np.cos(angle / 2), np.sin(angle / 2)
    return q


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[0] * b[0] - a[1:] @ b[1:], *(a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:]))])


def test_the_rotation_error_is_in_the_hands_own_frame():
    from app.pilot.steering import rotation_error

    np.testing.assert_allclose(rotation_error(quat_about(0, 0.3), quat_about(0, 0.3)), 0.0, atol=1e-12)
    np.testing.assert_allclose(rotation_error(quat_about(2, 0.0), quat_about(2, 0.4)), [0, 0, 0.4], atol=1e-12)
    # the hand yawed by 90 degrees; the target is that turned by 0.4 rad about the world's x axis,
    # which is the hand's own -y axis: a pitch of the hand
    yawed = quat_about(2, np.pi / 2)
    err = rotation_error(yawed, qmul(quat_about(0, 0.4), yawed))
    np.testing.assert_allclose(err, [0.0, -0.4, 0.0], atol=1e-9)


def test_under_mode_switching_it_turns_the_hand_in_a_rotation_mode():
    goal = np.array([0.5, 0.0, 0.4])
    s = ViaPointSteering([ViaPoint(goal, False, quat_about(0, 0.5)), ViaPoint(goal, False)])
    table = PoseTable({"/world/hand": goal.copy()}, {"/world/hand": np.array([1.0, 0, 0, 0])}, 0.0)
    c = s.act(0.0, {"mode": "translate XY"}, table)
    assert c.presses == {"mode": 1}  # at the right place, wrongly turned: not a translation
    c = s.act(0.5, {"mode": "rotate roll/yaw"}, table)
    assert c.presses == {} and c.axes == (1.0, 0.0)  # roll at full deflection
    assert s.index == 0  # not reached while turned
