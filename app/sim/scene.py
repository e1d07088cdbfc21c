"""The cup task scene, built in code around the Panda: a table with a rim, a blue
box with a cup on top, the cup's contents, a red container in the middle and a
green bin in the far corner. Positions are in metres, the robot base at the origin,
x forward, y to the left, the table top at z = 0."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from app.sim.robot import panda_spec

GEOM = mujoco.mjtGeom
# Contact bits (MuJoCo: two geoms touch if contype of one & conaffinity of the other).
# Robot, table, box, container and bin keep MuJoCo's default 1/1.
WORLD_BIT = 1
CONTENTS_BIT = 2  # the spheres, and the cup's inner walls they rest against
CUP_SHELL_BIT = 4  # the cup's smooth outside: touches the world, never the contents
COLLISION_ONLY_GROUP = 3  # geom group of shapes that collide but are not drawn


@dataclass(frozen=True)
class SceneConfig:
    """Geometry of the task; the defaults are reachable from the start pose."""

    box_pos: tuple[float, float] = (0.50, -0.30)  # blue box centre (x, y)
    box_size: tuple[float, float, float] = (0.05, 0.05, 0.1375)  # half sizes; top at 0.275 m
    cup_radius: float = 0.030
    cup_height: float = 0.085
    cup_wall: float = 0.004
    cup_staves: int = 10  # fewer staves, fewer contacts: physics speed
    cup_mass: float = 0.15  # kg, walls and bottom together
    n_spheres: int = 12
    sphere_radius: float = 0.006
    sphere_mass: float = 0.002
    container_pos: tuple[float, float] = (0.50, 0.05)  # red container centre
    container_half: float = 0.09  # inner half width
    container_height: float = 0.07
    container_floor: float = 0.02  # thick, so spheres do not sink through it
    bin_pos: tuple[float, float] = (0.30, 0.45)  # green bin, far corner
    bin_half: float = 0.11
    bin_height: float = 0.14
    table_half: tuple[float, float] = (0.75, 0.75)
    table_center_x: float = 0.40
    rim_height: float = 0.04
    #: let resting bodies (contents in a cup standing still) sleep: MuJoCo skips them until
    #: something touches their island, which doubles the physics rate of the resting scene
    sleep: bool = True

    @property
    def cup_rest_z(self) -> float:
        """Height of the cup's bottom when it stands on the box [m]."""
        return 2 * self.box_size[2]


def _add_open_box(body: mujoco.MjsBody, half: float, height: float, wall: float, floor: float,
                  rgba: list[float], name: str) -> None:
    """Four walls and a floor, inner half width ``half``, bottom at the body origin."""
    body.add_geom(name=f"{name}_floor", type=GEOM.mjGEOM_BOX, size=[half + wall, half + wall, floor / 2],
                  pos=[0, 0, floor / 2], rgba=rgba)
    for i, (dx, dy) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        size = [wall / 2, half + wall, height / 2] if dx else [half + wall, wall / 2, height / 2]
        body.add_geom(name=f"{name}_wall{i}", type=GEOM.mjGEOM_BOX, size=size, rgba=rgba,
                      pos=[dx * (half + wall / 2), dy * (half + wall / 2), height / 2])


def _add_cup(spec: mujoco.MjSpec, cfg: SceneConfig) -> None:
    """A free body with two collision layers; origin at the bottom centre.

    Outside, one smooth cylinder (the shell) meets the fingers, the box and the bin:
    a polygon of staves has notches that a finger pad wedges into, so the cup
    would not fall when the gripper opens. Inside, staves and a bottom hold the
    contents; they touch only the contents. The shell is invisible, the staves
    are what a person sees.
    """
    x, y = cfg.box_pos
    cup = spec.worldbody.add_body(name="cup", pos=[x, y, cfg.cup_rest_z])
    cup.add_freejoint(name="cup_free")
    rgba = [0.92, 0.92, 0.95, 1]
    cup.add_geom(name="cup_shell", type=GEOM.mjGEOM_CYLINDER, size=[cfg.cup_radius, cfg.cup_height / 2, 0],
                 pos=[0, 0, cfg.cup_height / 2], mass=cfg.cup_mass * 0.5, friction=[1.2, 0.01, 0.001],
                 contype=CUP_SHELL_BIT, conaffinity=WORLD_BIT, rgba=[1, 1, 1, 0], group=COLLISION_ONLY_GROUP)
    n = cfg.cup_staves
    r_mid = cfg.cup_radius - cfg.cup_wall / 2
    half_width = cfg.cup_radius * math.tan(math.pi / n) + 0.001  # staves overlap a little
    for i in range(n):
        a = 2 * math.pi * i / n
        cup.add_geom(name=f"cup_stave{i}", type=GEOM.mjGEOM_BOX, rgba=rgba,
                     size=[cfg.cup_wall / 2, half_width, cfg.cup_height / 2],
                     pos=[r_mid * math.cos(a), r_mid * math.sin(a), cfg.cup_height / 2],
                     quat=[math.cos(a / 2), 0, 0, math.sin(a / 2)], mass=cfg.cup_mass * 0.4 / n,
                     contype=0, conaffinity=CONTENTS_BIT)
    cup.add_geom(name="cup_bottom", type=GEOM.mjGEOM_CYLINDER, rgba=rgba, contype=0, conaffinity=CONTENTS_BIT,
                 size=[cfg.cup_radius, 0.003, 0], pos=[0, 0, 0.003], mass=cfg.cup_mass * 0.1)


def _add_contents(spec: mujoco.MjSpec, cfg: SceneConfig) -> None:
    """Spheres stacked in layers inside the cup."""
    x, y = cfg.box_pos
    r = cfg.sphere_radius
    ring = cfg.cup_radius - cfg.cup_wall - r - 0.001
    per_layer = 6
    for i in range(cfg.n_spheres):
        layer, k = divmod(i, per_layer)
        a = 2 * math.pi * k / per_layer + layer * math.pi / per_layer
        rr = 0.0 if k == per_layer - 1 else ring * 0.75
        body = spec.worldbody.add_body(name=f"ball{i}", pos=[x + rr * math.cos(a), y + rr * math.sin(a),
                                                             cfg.cup_rest_z + 0.007 + r + layer * 2.05 * r])
        body.add_freejoint(name=f"ball{i}_free")
        body.add_geom(name=f"ball{i}_geom", type=GEOM.mjGEOM_SPHERE, size=[r, 0, 0], mass=cfg.sphere_mass,
                      contype=CONTENTS_BIT, conaffinity=CONTENTS_BIT | WORLD_BIT,
                      rgba=[0.95, 0.75, 0.1, 1], friction=[0.6, 0.005, 0.0005])


def build_spec(cfg: SceneConfig = SceneConfig()) -> mujoco.MjSpec:
    """The whole task as an MjSpec (compile with ``spec.compile()``)."""
    spec = panda_spec()
    spec.option.timestep = 1.0 / 480.0  # 8 physics substeps per 60 Hz control step
    if cfg.sleep:
        spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    wb = spec.worldbody
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    wb.add_light(name="sun", pos=[0.4, 0.0, 2.0], dir=[0, 0, -1], diffuse=[0.6, 0.6, 0.6],
                 type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    wb.add_camera(name="overview", pos=[1.6, -0.9, 1.1], xyaxes=[0.5, 0.87, 0, -0.35, 0.2, 0.92])
    tx, (hx, hy) = cfg.table_center_x, cfg.table_half
    wb.add_geom(name="table", type=GEOM.mjGEOM_BOX, size=[hx, hy, 0.02], pos=[tx, 0, -0.02],
                rgba=[0.55, 0.42, 0.3, 1])
    rim = [0.45, 0.33, 0.22, 1]
    for i, (dx, dy) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        size = [0.01, hy, cfg.rim_height / 2] if dx else [hx, 0.01, cfg.rim_height / 2]
        wb.add_geom(name=f"rim{i}", type=GEOM.mjGEOM_BOX, size=size, rgba=rim,
                    pos=[tx + dx * hx, dy * hy, cfg.rim_height / 2])
    bx, by = cfg.box_pos
    wb.add_geom(name="blue_box", type=GEOM.mjGEOM_BOX, size=list(cfg.box_size),
                pos=[bx, by, cfg.box_size[2]], rgba=[0.15, 0.3, 0.85, 1])
    cx, cy = cfg.container_pos
    _add_open_box(wb.add_body(name="container", pos=[cx, cy, 0]), cfg.container_half, cfg.container_height,
                  0.006, cfg.container_floor, [0.85, 0.15, 0.15, 1], "container")
    gx, gy = cfg.bin_pos
    _add_open_box(wb.add_body(name="bin", pos=[gx, gy, 0]), cfg.bin_half, cfg.bin_height, 0.006, 0.01,
                  [0.15, 0.7, 0.25, 1], "bin")
    _add_cup(spec, cfg)
    _add_contents(spec, cfg)
    return spec
