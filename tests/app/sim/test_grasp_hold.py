"""A cup held from above stays in the hand: grasped at a person's pace, lifted,
carried at the mode-switching speeds, then held still.

The hand is driven as a participant drives it, through the real World: a
P-controller on the end effector, through the damped least-squares IK, gives
the joint velocities of each control step; pauses are zero input (the arm holds
its joint targets). Approach from above, pause, down, pause, close, pause, lift,
pause, carry, hold still. Slip is measured at the grasp: how far the cup's point
that lay between the pads when they closed has moved along the hand's approach
axis (down is positive), and tilt as the turn of the cup's axis in the hand,
both from the moment the fingers have closed. At the start pose the fingers
close along the world's x axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from app.sim.controllers import ModeSwitching
from app.sim.detectors import WorldProbe
from app.sim.ik import dls_velocity, site_jacobian
from app.sim.world import World

pytestmark = pytest.mark.slow

LINEAR_GAIN = 8.0  # 1/s, position error to end-effector velocity
ANGULAR_GAIN = 4.0  # 1/s, rotation error to angular velocity
APPROACH_SPEED = 0.03  # m/s, the last centimetres down to the cup
LIFT_SPEED = 0.04  # m/s
MAX_DROP_MM = 2.0
MAX_TILT_DEG = 5.0


class Hand:
    """Moves the end effector of a World along straight lines and turns, as a person would."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.target, self.rotation = world.ee_pose()

    def _track(self, velocity: np.ndarray | None = None, angular: np.ndarray | None = None) -> None:
        """One control step toward the targets, with feed-forward velocities [m/s, rad/s]."""
        w = self.world
        p, r = w.ee_pose()
        rot_error = Rotation.from_matrix(self.rotation @ r.T).as_rotvec()
        velocity = np.zeros(3) if velocity is None else velocity
        angular = np.zeros(3) if angular is None else angular
        twist = np.concatenate([velocity + LINEAR_GAIN * (self.target - p), angular + ANGULAR_GAIN * rot_error])
        w.step(dls_velocity(site_jacobian(w.model, w.data, w.ee_site, w.arm_dof_adr), twist))

    def move(self, delta, speed: float, settle_s: float = 0.3) -> None:
        """A straight line of ``delta`` (3,) [m] at ``speed`` [m/s], started and stopped at once
        (a stick pushed fully and let go), then ``settle_s`` of tracking."""
        start, delta = self.target.copy(), np.asarray(delta, dtype=np.float64)
        steps = max(1, int(np.ceil(np.linalg.norm(delta) / speed / self.world.dt)))
        for k in range(1, steps + 1):
            self.target = start + delta * k / steps
            self._track(delta / (steps * self.world.dt))
        for _ in range(round(settle_s / self.world.dt)):
            self._track()

    def turn(self, rotvec, speed: float, settle_s: float = 0.3) -> None:
        """Turn the hand by ``rotvec`` (3,) [rad, world frame] at ``speed`` [rad/s]."""
        rotvec = np.asarray(rotvec, dtype=np.float64)
        start = Rotation.from_matrix(self.rotation)
        path = Slerp([0.0, 1.0], Rotation.concatenate([start, Rotation.from_rotvec(rotvec) * start]))
        steps = max(1, int(np.ceil(np.linalg.norm(rotvec) / speed / self.world.dt)))
        for k in range(1, steps + 1):
            self.rotation = path(k / steps).as_matrix()
            self._track(angular=rotvec / (steps * self.world.dt))
        for _ in range(round(settle_s / self.world.dt)):
            self._track()

    def still(self, seconds: float) -> None:
        """No input."""
        for _ in range(round(seconds / self.world.dt)):
            self.world.step(np.zeros(7))


def cup_in_hand(world: World) -> tuple[np.ndarray, np.ndarray]:
    """The cup's origin (3,) [m] and rotation (3, 3) in the end-effector frame."""
    p, r = world.ee_pose()
    c, q = world.body_pose("cup")
    return r.T @ (c - p), r.T @ Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix()


def tilt_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between the z axes of two rotations [deg]."""
    return float(np.degrees(np.arccos(np.clip(a[:, 2] @ b[:, 2], -1.0, 1.0))))


def fingertip_depth(world: World) -> float:
    """How far the fingertips reach below the end-effector site [m]."""
    m, d = world.model, world.data
    lowest = np.inf
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == m.body("left_finger").id and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH \
                and m.geom_contype[g]:
            mesh = m.geom_dataid[g]
            verts = m.mesh_vert[m.mesh_vertadr[mesh]:m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]]
            lowest = min(lowest, float((d.geom_xpos[g] + verts @ d.geom_xmat[g].reshape(3, 3).T)[:, 2].min()))
    return float(world.ee_pose()[0][2] - lowest)


@dataclass(frozen=True)
class Grasp:
    """A top grasp and what a person does with it."""

    tips: float  # height of the fingertips above the cup's bottom, as a fraction of its height
    offset: tuple[float, float] = (0.0, 0.0)  # of the hand from the cup's axis (x, y) [m]; fingers close along x
    press_m: float = 0.0  # how far past the palm's first touch of the rim the hand goes down
    nudge_m: float = 0.0  # a push along x before the fingers close (one finger tips the cup)
    tilt_deg: float = 0.0  # the hand tilted about y (across the fingers): the pads meet the cup unevenly
    hold_s: float = 20.0


@dataclass
class Held:
    """What became of the cup, from the moment the fingers had closed."""

    drop_mm: float  # slip at the grasp along the approach axis, down positive
    tilt_deg: float  # turn of the cup's axis in the hand
    pushed_down_mm: float  # how far the cup sank into the box before the lift
    tilted_before_closing_deg: float  # the cup's tilt from upright just before the fingers closed
    fingers_touching: int  # at the end of the hold
    cup_above_box_m: float  # the cup's bottom above the box top at the end


def close_on_cup(world: World, grasp: Grasp) -> tuple[Hand, float]:
    """From the start pose: above the cup, pause, down to the grasp, pause, (nudge, pause,)
    close, pause. Returns the hand and the cup's tilt from upright as the fingers began to close [deg]."""
    world.reset_scene()
    s, hand = world.scene, Hand(world)
    cup, _ = world.body_pose("cup")
    ee_height = s.cup_rest_z + grasp.tips * s.cup_height + fingertip_depth(world)
    x, y = cup[0] + grasp.offset[0], cup[1] + grasp.offset[1]
    if grasp.tilt_deg:
        hand.rotation = Rotation.from_rotvec([0.0, np.radians(grasp.tilt_deg), 0.0]).as_matrix() @ hand.rotation
    hand.move([x, y, s.cup_rest_z + s.cup_height + 0.06] - hand.target, 0.12)
    hand.still(0.5)
    hand.move([0.0, 0.0, ee_height - grasp.press_m - hand.target[2]], APPROACH_SPEED)
    hand.still(0.7)
    if grasp.nudge_m:
        hand.move([grasp.nudge_m, 0.0, 0.0], 0.02)
        hand.still(0.3)
    tilted = tilt_deg(np.eye(3), cup_rotation(world))
    world.set_gripper(True)
    hand.still(1.2)
    return hand, tilted


def cup_rotation(world: World) -> np.ndarray:
    """The cup's rotation (3, 3) in the world frame."""
    return Rotation.from_quat(world.body_pose("cup")[1][[1, 2, 3, 0]]).as_matrix()


def contents_in_cup(world: World) -> int:
    """How many of the contents lie within the cup's walls."""
    s = world.scene
    c, r = world.body_pose("cup")[0], cup_rotation(world)
    inside = 0
    for i in range(s.n_spheres):
        p = r.T @ (world.body_pose(f"ball{i}")[0] - c)
        inside += bool(np.hypot(p[0], p[1]) < s.cup_radius and -0.005 < p[2] < s.cup_height)
    return inside


def grasp_and_hold(world: World, grasp: Grasp, carry_speed: float, turn_speed: float) -> Held:
    s = world.scene
    hand, tilted = close_on_cup(world, grasp)
    rel0, rot0 = cup_in_hand(world)
    at_grasp = rot0.T @ -rel0  # the point between the pads, in the cup's frame
    pushed_down = s.cup_rest_z - world.body_pose("cup")[0][2]
    hand.move([0.0, 0.0, 0.10], LIFT_SPEED)
    hand.still(1.0)
    # carry: sideways, up, a turn of the hand about the vertical, and back
    hand.move([0.0, 0.15, 0.0], carry_speed)
    hand.move([0.0, 0.0, 0.05], carry_speed)
    hand.turn([0.0, 0.0, 0.6], turn_speed)
    hand.move([0.10, 0.0, 0.0], carry_speed)
    hand.move([-0.10, 0.0, 0.0], carry_speed)
    hand.turn([0.0, 0.0, -0.6], turn_speed)
    hand.still(grasp.hold_s)
    rel, rot = cup_in_hand(world)
    return Held(drop_mm=float((rel + rot @ at_grasp)[2] * 1e3), tilt_deg=tilt_deg(rot0, rot),
                pushed_down_mm=float(pushed_down * 1e3), tilted_before_closing_deg=tilted,
                fingers_touching=len(WorldProbe(world).finger_contacts()),
                cup_above_box_m=float(world.body_pose("cup")[0][2] - s.cup_rest_z))


@pytest.fixture(scope="module")
def world() -> World:
    return World()


@pytest.fixture(scope="module")
def speeds() -> tuple[float, float]:
    """The fastest a participant moves the hand in mode switching: full stick [m/s, rad/s]."""
    ms = ModeSwitching()
    return ms.linear_speed, ms.angular_speed


@pytest.mark.parametrize("grasp", [
    Grasp(tips=0.45, hold_s=60.0),  # the palm on the rim
    Grasp(tips=0.55, offset=(0.0, 0.006)),
    Grasp(tips=2 / 3, offset=(0.006, 0.0)),  # one finger pushes the cup 6 mm across the box first
    Grasp(tips=2 / 3, offset=(-0.0042, 0.0042)),
], ids=["palm-on-rim-60s", "mid-6mm-along-pads", "high-6mm-across", "high-6mm-diagonal"])
def test_a_held_cup_stays_in_the_hand(world, speeds, grasp):
    held = grasp_and_hold(world, grasp, *speeds)
    assert held.fingers_touching == 2 and held.cup_above_box_m > 0.1, held
    assert held.drop_mm < MAX_DROP_MM and held.tilt_deg < MAX_TILT_DEG, held


@pytest.mark.parametrize("grasp", [
    Grasp(tips=0.45, press_m=0.004),
    Grasp(tips=0.55, nudge_m=0.016),
    Grasp(tips=0.55, tilt_deg=5.0),
], ids=["pushed-down", "nudged-over", "hand-tilted"])
def test_an_imperfect_grasp_holds_too(world, speeds, grasp):
    held = grasp_and_hold(world, grasp, *speeds)
    if grasp.press_m:
        assert held.pushed_down_mm > 1.0, held  # the palm really pushed the cup into the box
    if grasp.nudge_m:
        assert held.tilted_before_closing_deg > 2.0, held  # the finger really tipped it
    assert held.fingers_touching == 2 and held.cup_above_box_m > 0.1, held
    assert held.drop_mm < MAX_DROP_MM and held.tilt_deg < MAX_TILT_DEG, held


def test_a_held_cup_pours_out_when_turned_120_degrees_and_stays_in_the_hand(world, speeds):
    # held high, the palm clears the rim enough for the contents to leave between them
    hand, _ = close_on_cup(world, Grasp(tips=2 / 3))
    rel0, rot0 = cup_in_hand(world)
    at_grasp = rot0.T @ -rel0
    hand.move([0.0, 0.0, 0.10], LIFT_SPEED)
    hand.move([0.0, 0.20, 0.0], speeds[0] / 2)
    assert contents_in_cup(world) == world.scene.n_spheres
    hand.turn([np.radians(120.0), 0.0, 0.0], speeds[1])  # about the pad axis
    hand.still(1.0)
    assert tilt_deg(np.eye(3), cup_rotation(world)) > 110.0
    assert contents_in_cup(world) <= 1
    rel, rot = cup_in_hand(world)
    assert (rel + rot @ at_grasp)[2] * 1e3 < MAX_DROP_MM and tilt_deg(rot0, rot) < MAX_TILT_DEG


def test_opening_the_gripper_lets_the_cup_fall_free(world):
    hand, _ = close_on_cup(world, Grasp(tips=0.55))
    hand.move([0.0, 0.0, 0.10], LIFT_SPEED)
    hand.move([0.0, 0.15, 0.0], 0.10)  # off the box, over the table
    hand.still(0.5)
    assert len(WorldProbe(world).finger_contacts()) == 2
    world.set_gripper(False)
    hand.still(1.5)
    assert not WorldProbe(world).finger_contacts()
    assert world.body_pose("cup")[0][2] < 0.02  # on the table, 0.38 m below the hand
