"""MuJoCo geometry as triangle meshes, merged per body and colour: pure NumPy, no server.

Every visual geom of a body becomes vertices in the body's frame, so one pose per body
places them all, and the geoms of one body and colour are merged into one
:class:`MeshPart`: the viewer sends a few meshes per body instead of one per geom.
Units: metres; colours are RGBA in [0, 1]. Which geoms are visual and which types are
supported: docs/design.md, "app/sim/viewer/meshes.py".
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

GEOM = mujoco.mjtGeom
VISUAL_GROUPS: tuple[int, ...] = (0, 1, 2)
DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)  # MuJoCo's geom rgba default: a material, if any, wins over it
PLANE_HALF = 2.0  # half extent [m] given to an infinite plane
PLANE_DROP = 0.001  # the plane is drawn this far below its surface, so coplanar tops do not flicker
PLANE_THICKNESS = 0.01
SEGMENTS = 24  # around the axis of round primitives
RINGS = 8  # from pole to equator of spheres and capsule caps


@dataclass(frozen=True)
class MeshPart:
    """Triangles of one colour: ``vertices`` (V, 3) float32 [m], ``faces`` (F, 3) int32,
    counter-clockwise seen from outside; ``rgba`` (4,) in [0, 1]."""

    vertices: np.ndarray
    faces: np.ndarray
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class BodyMesh:
    """The visual geometry of one body, in the body frame. ``static``: welded to the
    world (never moves), so a viewer sends its pose once; ``symmetric``: one colour of
    spheres centred on the body origin, so its rotation cannot be seen (not worth sending)."""

    body_id: int
    name: str
    static: bool
    parts: tuple[MeshPart, ...]
    symmetric: bool = False

    @property
    def vertex_count(self) -> int:
        return sum(len(p.vertices) for p in self.parts)

    @property
    def face_count(self) -> int:
        return sum(len(p.faces) for p in self.parts)


# --- primitives, in the geom frame --------------------------------------------------
def box(half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Box of half sizes (3,): 24 vertices (4 per side, for sharp edges), 12 faces."""
    half = np.asarray(half, dtype=np.float64)
    verts: list[np.ndarray] = []
    faces: list[list[int]] = []
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3  # e_u x e_v = e_axis
        for sign in (1.0, -1.0):
            if sign < 0:
                u, v = v, u  # flip the winding so the normal points out
            quad = np.zeros((4, 3))
            quad[:, axis] = sign * half[axis]
            quad[:, u] = np.array([-1, 1, 1, -1]) * half[u]
            quad[:, v] = np.array([-1, -1, 1, 1]) * half[v]
            base = len(verts) * 4
            verts.append(quad)
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return np.concatenate(verts), np.array(faces)


def revolve(radius: np.ndarray, z: np.ndarray, segments: int = SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """Surface of revolution about z of a profile (K,) radii and (K,) heights, from top
    to bottom; a zero radius is a single pole vertex. Faces wind counter-clockwise seen
    from outside (away from the axis, or up for a disc going outwards at the top)."""
    theta = 2 * np.pi * np.arange(segments) / segments
    rings, verts = [], []
    count = 0
    for r, h in zip(radius, z):
        if r == 0.0:
            verts.append(np.array([[0.0, 0.0, h]]))
            rings.append(np.full(segments, count))
            count += 1
        else:
            verts.append(np.stack([r * np.cos(theta), r * np.sin(theta), np.full(segments, h)], axis=1))
            rings.append(count + np.arange(segments))
            count += segments
    faces = []
    for top, bottom in zip(rings[:-1], rings[1:]):
        a, b = top, np.roll(top, -1)
        c, d = bottom, np.roll(bottom, -1)
        faces.append(np.stack([a, c, d], axis=1))
        faces.append(np.stack([a, d, b], axis=1))
    f = np.concatenate(faces)
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]  # drop pole slivers
    return np.concatenate(verts), f


def capsule(radius: float, half_length: float, segments: int = SEGMENTS,
            rings: int = RINGS) -> tuple[np.ndarray, np.ndarray]:
    """Capsule along z: cylinder of ``half_length`` [m] with hemispherical caps; a sphere if 0."""
    phi = np.linspace(0.0, np.pi / 2, rings + 1)
    top_r, top_z = radius * np.sin(phi), radius * np.cos(phi) + half_length
    if half_length > 0:
        r = np.concatenate([top_r, top_r[::-1]])
        z = np.concatenate([top_z, -top_z[::-1]])
    else:
        r = np.concatenate([top_r, top_r[::-1][1:]])
        z = np.concatenate([top_z, -top_z[::-1][1:]])
    return revolve(r, z, segments)


def cylinder(radius: float, half_length: float, segments: int = SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """Closed cylinder along z: top disc, side and bottom disc with separate edge vertices."""
    h = half_length
    pieces = [revolve(np.array([0.0, radius]), np.array([h, h]), segments),
              revolve(np.array([radius, radius]), np.array([h, -h]), segments),
              revolve(np.array([radius, 0.0]), np.array([-h, -h]), segments)]
    return concatenate(pieces)


def concatenate(pieces: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Join (vertices, faces) pairs into one, offsetting the face indices."""
    verts, faces, offset = [], [], 0
    for v, f in pieces:
        verts.append(v)
        faces.append(np.asarray(f) + offset)
        offset += len(v)
    return np.concatenate(verts), np.concatenate(faces)


# --- geoms -------------------------------------------------------------------------
def is_visual(model: mujoco.MjModel, geom: int, groups: tuple[int, ...] = VISUAL_GROUPS) -> bool:
    """A geom a viewer should draw: in a visual group and not fully transparent."""
    return int(model.geom_group[geom]) in groups and geom_rgba(model, geom)[3] > 0.0


def geom_rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    """(4,) colour as MuJoCo draws it: the geom's own rgba unless it is the default and the
    geom has a material; a textured material is tinted by its texture's mean colour."""
    rgba = np.array(model.geom_rgba[geom], dtype=np.float64)
    mat = int(model.geom_matid[geom])
    if mat < 0 or not np.allclose(rgba, DEFAULT_RGBA):
        return rgba
    rgba = np.array(model.mat_rgba[mat], dtype=np.float64)
    tex = next((int(t) for t in np.atleast_1d(model.mat_texid[mat]) if t >= 0), -1)
    if tex >= 0:
        rgba[:3] *= texture_mean_rgb(model, tex)
    return rgba


def texture_mean_rgb(model: mujoco.MjModel, tex: int) -> np.ndarray:
    """(3,) mean colour in [0, 1] of a texture (grey for one channel)."""
    n = int(model.tex_width[tex] * model.tex_height[tex])
    ch = int(model.tex_nchannel[tex])
    adr = int(model.tex_adr[tex])
    texels = np.asarray(model.tex_data[adr:adr + n * ch], dtype=np.float64).reshape(n, ch)
    mean = texels.mean(axis=0) / 255.0
    return np.repeat(mean[:1], 3) if ch < 3 else mean[:3]


def mesh_arrays(model: mujoco.MjModel, mesh: int, weld: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) of a mesh asset, in its geom's frame. ``weld`` merges
    coincident vertices (MuJoCo stores the Panda's visual meshes about 6x unshared)."""
    va, vn = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    fa, fn = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
    verts = np.asarray(model.mesh_vert[va:va + vn], dtype=np.float32)
    faces = np.asarray(model.mesh_face[fa:fa + fn], dtype=np.int64)
    if weld:
        verts, inverse = np.unique(verts, axis=0, return_inverse=True)
        faces = inverse.reshape(-1)[faces]
    return verts, faces


def geom_arrays(model: mujoco.MjModel, geom: int, weld: bool = True) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (V, 3) [m] in the geom frame and faces (F, 3), or None for an unsupported type."""
    kind, size = int(model.geom_type[geom]), np.asarray(model.geom_size[geom], dtype=np.float64)
    if kind == GEOM.mjGEOM_MESH:
        return mesh_arrays(model, int(model.geom_dataid[geom]), weld)
    if kind == GEOM.mjGEOM_BOX:
        return box(size)
    if kind == GEOM.mjGEOM_SPHERE:
        return capsule(size[0], 0.0)
    if kind == GEOM.mjGEOM_ELLIPSOID:
        v, f = capsule(1.0, 0.0)
        return v * size, f
    if kind == GEOM.mjGEOM_CAPSULE:
        return capsule(size[0], size[1])
    if kind == GEOM.mjGEOM_CYLINDER:
        return cylinder(size[0], size[1])
    if kind == GEOM.mjGEOM_PLANE:
        half = np.where(size[:2] > 0, size[:2], PLANE_HALF)
        v, f = box(np.array([half[0], half[1], PLANE_THICKNESS / 2]))
        return v - np.array([0.0, 0.0, PLANE_DROP + PLANE_THICKNESS / 2]), f
    return None


def transform(points: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """(N, 3) points moved by a pose: position (3,) and quaternion (4,), w first."""
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat, dtype=np.float64))
    return np.asarray(points, dtype=np.float64) @ rot.reshape(3, 3).T + np.asarray(pos, dtype=np.float64)


def geom_in_body(model: mujoco.MjModel, geom: int, weld: bool = True) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (V, 3) [m] in the frame of the geom's body, and faces (F, 3)."""
    arrays = geom_arrays(model, geom, weld)
    if arrays is None:
        return None
    verts, faces = arrays
    return transform(verts, model.geom_pos[geom], model.geom_quat[geom]), faces


def is_static(model: mujoco.MjModel, body: int) -> bool:
    """Welded to the world body and not a mocap body: its pose never changes."""
    return int(model.body_weldid[body]) == 0 and int(model.body_mocapid[body]) < 0


def body_name(model: mujoco.MjModel, body: int) -> str:
    """The body's name made safe for a scene path, or ``body_<id>`` if it has none."""
    name = model.body(body).name
    safe = "".join(c if c.isalnum() or c in "_-" else "_" for c in name)
    return safe or f"body_{body}"


def body_meshes(model: mujoco.MjModel, groups: tuple[int, ...] = VISUAL_GROUPS,
                weld: bool = True) -> list[BodyMesh]:
    """The visual geometry of every body that has some, one :class:`MeshPart` per colour."""
    per_body: dict[int, dict[tuple[float, ...], list[tuple[np.ndarray, np.ndarray]]]] = {}
    asymmetric: set[int] = set()
    for g in range(model.ngeom):
        if not is_visual(model, g, groups):
            continue
        arrays = geom_in_body(model, g, weld)
        if arrays is None:
            continue
        if int(model.geom_type[g]) != GEOM.mjGEOM_SPHERE or np.abs(model.geom_pos[g]).max() > 1e-9:
            asymmetric.add(int(model.geom_bodyid[g]))
        key = tuple(float(c) for c in np.round(geom_rgba(model, g), 4))
        per_body.setdefault(int(model.geom_bodyid[g]), {}).setdefault(key, []).append(arrays)
    out, used = [], set()
    for b in sorted(per_body):
        name = body_name(model, b)
        name = f"{name}_{b}" if name in used else name  # two names made the same by body_name()
        used.add(name)
        parts = []
        for rgba, pieces in per_body[b].items():
            v, f = concatenate(pieces)
            parts.append(MeshPart(v.astype(np.float32), f.astype(np.int32), rgba))  # type: ignore[arg-type]
        symmetric = b not in asymmetric and len(parts) == 1
        out.append(BodyMesh(b, name, is_static(model, b), tuple(parts), symmetric))
    return out


def visual_bounds(model: mujoco.MjModel, data: mujoco.MjData, groups: tuple[int, ...] = VISUAL_GROUPS,
                  include_planes: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """World-frame box (lower (3,), upper (3,)) [m] around the visual geoms' bounding boxes
    at the current state (``data`` after mj_forward); planes are left out by default."""
    ids = [g for g in range(model.ngeom) if is_visual(model, g, groups)
           and (include_planes or int(model.geom_type[g]) != GEOM.mjGEOM_PLANE)]
    if not ids:
        return np.zeros(3), np.zeros(3)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)
    aabb = model.geom_aabb[ids]  # (G, 6): centre and half sizes in the geom frame
    corners = aabb[:, None, :3] + signs[None] * aabb[:, None, 3:]  # (G, 8, 3)
    rot = data.geom_xmat[ids].reshape(-1, 3, 3)
    world = np.einsum("gij,gkj->gki", rot, corners) + data.geom_xpos[ids][:, None]
    return world.reshape(-1, 3).min(axis=0), world.reshape(-1, 3).max(axis=0)



def cluster(part: MeshPart, cell: float, min_faces: int = 0) -> MeshPart:
    """``part`` simplified by vertex clustering (Rossignac and Borrel): the vertices in
    each cube of ``cell`` [m] become one at their mean, and faces that collapse are
    dropped. Detail under the cell size goes; silhouettes and flat areas stay. A part
    of at most ``min_faces`` faces (a finger, the cup: small, and what a participant
    watches closely) is returned as it is, as is every part for ``cell`` <= 0."""
    if cell <= 0 or len(part.faces) <= min_faces:
        return part
    keys = np.floor(part.vertices / cell).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, part.vertices)
    faces = inverse[part.faces]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces = faces[keep]
    faces = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)[1]
    faces = inverse[part.faces][keep][np.sort(faces)]  # one of each triangle, its winding kept
    used, remap = np.unique(faces, return_inverse=True)
    verts = (sums / counts[:, None])[used]
    return MeshPart(verts.astype(np.float32), remap.reshape(-1, 3).astype(np.int32), part.rgba)
