"""One sample per control step of a running trial (:class:`app.sample.Sample`), as the loop
hands it to its sink."""

from __future__ import annotations

import mujoco
import numpy as np

from app.sample import FLAG_GRIPPER_CLOSED, FLAG_RESETTING, FLAG_STALE_INPUT, Sample
from app.sim.arm import Arm


def sample_flags(world: Arm, stale: bool) -> int:
    """The sample's flag bits: the arm resetting, the gripper closed, the input stale
    (old, hidden page or no connection)."""
    return ((FLAG_RESETTING if world.is_resetting else 0) | (FLAG_GRIPPER_CLOSED if world.gripper_closed else 0)
            | (FLAG_STALE_INPUT if stale else 0))


class SampleBuilder:
    """Reads a world after its control step into a fresh :class:`Sample` (arrays copied);
    a real arm's (no simulated scene) has no cup."""

    def __init__(self, world: Arm) -> None:
        self.world = world
        self._cup = world.model.body("cup").id if world.simulated_scene else None

    def __call__(self, t: float, stick: np.ndarray, buttons: int, qdot: np.ndarray, flags: int) -> Sample:
        """t: trial time [s]; stick (2,) applied; buttons: presses applied (bit mask); qdot (7,)
        commanded [rad/s]; flags: :func:`sample_flags`."""
        w = self.world
        d = w.data
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, d.site_xmat[w.ee_site])
        cup = self._cup
        return Sample(t=t, stick=(float(stick[0]), float(stick[1])), buttons=buttons, q=w.joint_positions(),
                      qd_cmd=np.array(qdot, dtype=np.float64), ee_pos=d.site_xpos[w.ee_site].copy(), ee_quat=quat,
                      cup_pos=None if cup is None else d.xpos[cup].copy(),
                      cup_quat=None if cup is None else d.xquat[cup].copy(), flags=flags,
                      gripper_m=w.gripper_opening())
