"""The Menagerie Franka Panda as an editable MjSpec, with the settings that make
the cup task hold (measured in a prototype, docs/design.md section 3b, and for the
held cup in tests/app/sim/test_grasp_hold.py)."""

from __future__ import annotations

import mujoco

from app.sim.errors import RobotModelError

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
ARM_BODIES = ("link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7",
              "hand", "left_finger", "right_finger")
FINGERS = ("left_finger", "right_finger")
GRIPPER_ACTUATOR = "actuator8"
# How a held cup slips in MuJoCo: friction is a stiff damper, so under a steady load it
# creeps at v = R f / b, with the regularisation R proportional to (1 - d) / d / impratio
# (d: the contact's impedance, solimp) and the damping b = 2 / (d timeconst) (solref).
# Grasps below are those of tests/app/sim/test_grasp_hold.py, 20 s held still, where the
# settings together let the cup slip at most 0.9 mm and tilt at most 2 degrees.
#: tendon stiffness [N/m]: closed on a 6 cm cup, about 22 N per finger (the Franka Hand
#: grips with up to 70 N). The Menagerie's 100 lets the cup slip out; 1000 let a cup that
#: a finger had tipped before closing slip 5.4 mm; 2000 squeezed that cup upright in the
#: hand, 4.3 degrees in a minute (1500: 2.9)
GRIPPER_KP = 1500.0
#: ratio of friction to normal impedance (elliptic cones), for every contact: with 10 the
#: cups slipped 0.5 to 1.4 mm; 100 keeps the contents resting in the cup awake for 5.5 s
#: instead of 2.5 s after a reset, which halves the physics speed of that time
IMPRATIO = 50.0
#: Menagerie default class of the fingertip's large pad, which becomes the rubber pad
PAD_CLASS = "fingertip_pad_collision_1"
#: the rubber pad: a capsule across the fingertip, radius and half length [m]
PAD_SIZE = (0.004, 0.0065)
#: its centre in the finger frame [m]: the face 0.5 mm proud of the four small pads
PAD_POS = (0.0, 0.0035, 0.0445)
#: contact dimensions: normal, two sliding, torsional. The pad touches the cup at one
#: point, about which the cup can turn: with condim 3 it slipped up to 2.8 mm and tilted
#: up to 4.8 degrees; rolling friction (condim 6) changed nothing measurable
PAD_CONDIM = 4
#: sliding, torsional [m] (a rubber patch of about 7.5 mm radius: 2/3 of it times 1.2)
#: and rolling [m] friction
PAD_FRICTION = (1.2, 0.006, 0.0002)
#: time constant [s] and damping ratio of the pad contact (MuJoCo keeps no less than two
#: 2.1 ms steps) and an impedance of 0.99 to 0.999 (default 0.9 to 0.95):
#: with the defaults the cup slipped 1.7 to 3.4 mm and tilted up to 11 degrees; an
#: impedance of 0.999 and more made the contact so hard that the cup skidded in carries
PAD_SOLREF = (0.005, 1.0)
PAD_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
#: palm contact time constant [s], half the default: a palm pressed on the rim sinks a
#: quarter as deep, so once lifted it pushes the cup less far through the pads (a grasp
#: pressed 4 mm past the rim: 0.9 mm instead of 1.8 mm). Stiffer, with solimp 0.95, and
#: the scripted side grasp, whose palm presses the rim, lost its grab in 1 of 6 runs
PALM_SOLREF = (0.01, 1.0)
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
    """Stiffer gripper with rubber fingertip pads, elliptic friction cones, gravity
    compensation, the ee site."""
    act = spec.actuator(GRIPPER_ACTUATOR)
    act.gainprm[0] = 0.04 * GRIPPER_KP / 255.0  # ctrl 0..255 maps to 0..0.04 m of tendon
    act.biasprm[:3] = [0.0, -GRIPPER_KP, -10.0]
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = IMPRATIO
    for name in ARM_BODIES:
        spec.body(name).gravcomp = 1.0
    for finger in FINGERS:
        _add_rubber_pad(spec.body(finger), f"{finger.split('_')[0]}_pad")
    palm = [g for g in spec.body("hand").geoms if g.classname.name == "collision"]
    if len(palm) != 1:
        raise RobotModelError(f"expected one collision geom on the Panda's hand, found {len(palm)}")
    palm[0].priority = 1  # its own contact parameters, not averaged with the other geom's
    palm[0].solref = list(PALM_SOLREF)
    spec.body("hand").add_site(name=EE_SITE, pos=list(EE_OFFSET), size=[0.006], rgba=[1, 0.6, 0, 0.8],
                               group=4)


def _add_rubber_pad(finger: mujoco.MjsBody, name: str) -> None:
    """Turn the fingertip's large pad into a rubber capsule across the finger, and let the
    four small pads beside it stop colliding.

    On a cylinder, flat boxes touch at their edges: the small pads gave 4 to 8 contacts
    that came and went as the cup rocked (each at the edge of its friction cone, 1.4 mm
    of slip in one carry); one box pad gave 2 contacts at its edges that still came and
    went. A capsule touches a cylinder at one point that moves smoothly; torsional
    friction (PAD_CONDIM) keeps the cup from turning about it. Priority 2 makes a contact
    take the pad's parameters instead of an average with the other geom's.
    """
    pads = [g for g in finger.geoms if g.classname.name.startswith("fingertip_pad_collision")]
    large = [g for g in pads if g.classname.name == PAD_CLASS]
    if len(large) != 1 or len(pads) < 2:
        raise RobotModelError(f"the Menagerie finger {finger.name!r} no longer has the fingertip pads "
                              f"this model expects ({len(pads)} pads, {len(large)} of class {PAD_CLASS})")
    pad = large[0]
    for small in pads:
        if small is not pad:
            small.contype = small.conaffinity = 0
    pad.name = name
    pad.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    pad.size = [PAD_SIZE[0], PAD_SIZE[1], 0.0]
    pad.pos = list(PAD_POS)
    pad.quat = [0.70710678, 0.0, 0.70710678, 0.0]  # capsule axis (z) along the finger's x, across the pad
    pad.condim = PAD_CONDIM
    pad.priority = 2
    pad.friction = list(PAD_FRICTION)
    pad.solref = list(PAD_SOLREF)
    pad.solimp = list(PAD_SOLIMP)
