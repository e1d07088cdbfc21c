"""The Menagerie Franka Panda as an editable MjSpec, with the settings that make
the cup task hold (measured in a prototype, docs/design.md section 3b)."""

from __future__ import annotations

import mujoco

from app.sim.errors import RobotModelError

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
ARM_BODIES = ("link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7",
              "hand", "left_finger", "right_finger")
GRIPPER_ACTUATOR = "actuator8"
GRIPPER_KP = 1000.0  # the Menagerie's 100 lets a 6 cm cup slip out
#: Franka joint velocity limits [rad/s]
VELOCITY_LIMITS = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
#: start pose [rad]: the Menagerie's ``home`` keyframe
HOME = (0.0, 0.0, 0.0, -1.57079, 0.0, 1.57079, -0.7853)
EE_SITE = "ee"
#: the end-effector site on joint 7's axis, between the fingertips [m, in the hand frame]
EE_OFFSET = (0.0, 0.0, 0.1034)


def panda_spec() -> mujoco.MjSpec:
    """The Panda from ``mujoco_menagerie`` (downloads once, or reads MENAGERIE_ROOT offline)."""
    try:
        import mujoco_menagerie

        spec = mujoco_menagerie.get("franka_emika_panda").spec()
    except Exception as exc:  # the package raises several kinds; all mean the same to a user
        raise RobotModelError(
            "cannot load the Franka Panda from mujoco_menagerie; without internet set MENAGERIE_ROOT "
            f"to a folder holding franka_emika_panda/ ({type(exc).__name__}: {exc})") from exc
    configure_for_cup_task(spec)
    return spec


def configure_for_cup_task(spec: mujoco.MjSpec) -> None:
    """Stiffer gripper, elliptic friction cones, gravity compensation, the ee site."""
    act = spec.actuator(GRIPPER_ACTUATOR)
    act.gainprm[0] = 0.04 * GRIPPER_KP / 255.0  # ctrl 0..255 maps to 0..0.04 m of tendon
    act.biasprm[:3] = [0.0, -GRIPPER_KP, -10.0]
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    for name in ARM_BODIES:
        spec.body(name).gravcomp = 1.0
    spec.body("hand").add_site(name=EE_SITE, pos=list(EE_OFFSET), size=[0.006], rgba=[1, 0.6, 0, 0.8],
                               group=4)
