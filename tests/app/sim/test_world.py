"""The simulated world: scene, commands, resets, limits, mode switching, detectors."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from app.sim.controllers import DEFAULT_MODES, ModeSwitching
from app.sim.detectors import DetectorConfig, SubtaskMonitor
from app.sim.errors import CommandError
from app.sim.world import World

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def world() -> World:
    return World()


@pytest.fixture()
def fresh(world: World) -> World:
    world.reset_scene()
    return world


def _full_state(w: World) -> np.ndarray:
    sig = mujoco.mjtState.mjSTATE_INTEGRATION
    out = np.empty(mujoco.mj_stateSize(w.model, sig))
    mujoco.mj_getState(w.model, w.data, out, sig)
    return out


def test_scene_has_the_task_objects(fresh):
    m = fresh.model
    for name in ("cup", "container", "bin", "ball0", f"ball{fresh.scene.n_spheres - 1}", "hand"):
        assert m.body(name).id > 0
    cup, _ = fresh.body_pose("cup")
    assert cup[2] == pytest.approx(fresh.scene.cup_rest_z, abs=2e-3)  # standing on the box
    balls = np.array([fresh.body_pose(f"ball{i}")[0] for i in range(fresh.scene.n_spheres)])
    assert (np.linalg.norm(balls[:, :2] - cup[:2], axis=1) < fresh.scene.cup_radius).all()  # in the cup
    assert fresh.dt == pytest.approx(1 / 60)


def test_scene_reset_restores_the_start_state_exactly(fresh):
    start = _full_state(fresh)
    fresh.set_gripper(True)
    for _ in range(40):
        fresh.step(np.full(7, 0.5))
    assert not np.array_equal(_full_state(fresh), start)
    fresh.reset_scene()
    np.testing.assert_array_equal(_full_state(fresh), start)
    assert fresh.time == 0.0 and not fresh.gripper_closed


def test_zero_input_holds_the_arm_still(fresh):
    p0, _ = fresh.ee_pose()
    for _ in range(600):  # 10 s
        fresh.step(np.zeros(7))
    assert np.linalg.norm(fresh.ee_pose()[0] - p0) < 1e-3


def test_joint_limits_hold_under_saturated_input(fresh):
    for sign in (1.0, -1.0):
        fresh.reset_scene()
        for _ in range(400):
            fresh.step(np.full(7, 50.0 * sign))
            q = fresh.joint_positions()
            assert (q >= fresh.lower - 0.03).all() and (q <= fresh.upper + 0.03).all()


def test_velocity_is_scaled_to_the_limits_keeping_direction(fresh):
    q0 = fresh.targets.copy()
    v = np.array([10.0, 5.0, 0, 0, 0, 0, 0])
    fresh.step(v)
    moved = fresh.targets - q0
    assert np.abs(moved[0]) == pytest.approx(fresh.velocity_limits[0] * fresh.dt)
    assert moved[1] / moved[0] == pytest.approx(0.5)


@pytest.mark.parametrize("bad", [np.full(7, np.nan), np.array([0, 0, np.inf, 0, 0, 0, 0]), np.zeros(6), "fast"])
def test_bad_commands_are_refused_and_the_arm_does_not_move(fresh, bad):
    q0 = fresh.joint_positions()
    with pytest.raises(CommandError):
        fresh.step(bad)
    np.testing.assert_array_equal(fresh.joint_positions(), q0)


@pytest.mark.parametrize("mode_index", range(len(DEFAULT_MODES)))
@pytest.mark.parametrize("axis", [0, 1])
def test_mode_switching_moves_along_the_commanded_axis(fresh, mode_index, axis):
    ctrl = ModeSwitching()
    for _ in range(mode_index):
        ctrl.next_mode()
    component = DEFAULT_MODES[ctrl.mode][axis]
    stick = np.eye(2)[axis]
    p0, r0 = fresh.ee_pose()
    for _ in range(20):
        fresh.step(ctrl.joint_velocity(fresh, stick))
    p1, r1 = fresh.ee_pose()
    if component < 3:
        moved = p1 - p0
        expected = np.eye(3)[component]
    else:  # rotation about the ee's own axis, as a rotation vector in the ee's start frame
        from scipy.spatial.transform import Rotation
        moved = (Rotation.from_matrix(r0).inv() * Rotation.from_matrix(r1)).as_rotvec()
        expected = np.eye(3)[component - 3]
    assert np.dot(moved, expected) / np.linalg.norm(moved) >= 0.95, (ctrl.mode, moved)


def test_mode_button_cycles_and_unknown_modes_are_named():
    ctrl = ModeSwitching()
    seen = [ctrl.mode]
    for _ in range(6):
        ctrl.next_mode()
        seen.append(ctrl.mode)
    assert seen[0] == seen[-1] == "translate_xy" and len(set(seen)) == 6
    with pytest.raises(ValueError, match="known modes: translate_xy"):
        ModeSwitching(modes=("fly",))


def test_detectors_stay_silent_on_near_misses(fresh):
    s = fresh.scene
    monitor = SubtaskMonitor(fresh, DetectorConfig())
    d, m = fresh.data, fresh.model
    # contents poured beside the container, the cup dropped beside the bin
    for i in range(s.n_spheres):
        adr = m.joint(f"ball{i}_free").qposadr[0]
        d.qpos[adr:adr + 3] = [s.container_pos[0], s.container_pos[1] - s.container_half - 0.05, 0.01]
    adr = m.joint("cup_free").qposadr[0]
    d.qpos[adr:adr + 3] = [s.bin_pos[0] - s.bin_half - 0.06, s.bin_pos[1], 0.0]
    mujoco.mj_forward(m, d)
    assert monitor.update() == []
    # and fire when the same things land inside
    for i in range(s.n_spheres):
        adr = m.joint(f"ball{i}_free").qposadr[0]
        d.qpos[adr:adr + 3] = [s.container_pos[0], s.container_pos[1], 0.03]
    adr = m.joint("cup_free").qposadr[0]
    d.qpos[adr:adr + 3] = [s.bin_pos[0], s.bin_pos[1], 0.02]
    mujoco.mj_forward(m, d)
    assert {e.name for e in monitor.update()} == {"pour", "dispose"}
    assert monitor.update() == []  # each fires once
