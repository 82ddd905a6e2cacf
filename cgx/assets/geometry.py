"""Object descriptions shared by every generator: collision parts, bodies, and their meshes.

A generator (boxes, chairs, IKEA-style families, the dishwasher, an imported mesh) describes an
object once, as an :class:`ObjectSpec` made of :class:`Part` s (boxes, capsules, cylinders or convex
mesh pieces) grouped into :class:`BodySpec` s. Everything else is derived from that one description:
the MJCF collision geoms (cgx.assets.mjcf), the watertight visual mesh (a manifold union of the
parts, :func:`union_mesh`), the shape-rule contact candidates (cgx.assets.contacts) and the mass
distribution. Keeping one source avoids visual and collision geometry drifting apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

# trimesh (about 2 s to import) and manifold3d are imported in the functions that make meshes: the sim
# and the run identity use this module's descriptions without them.

PartKind = Literal["box", "capsule", "cylinder", "mesh"]

# Circle resolution of visual meshes: 32 segments keep a 3 cm leg's polygon within 0.05 mm of the
# true cylinder, far inside the 2 mm tolerance the contact candidates are held to.
SEGMENTS = 32


@dataclass
class Part:
    """One convex collision piece, in its body's frame.

    box: ``size`` = half extents along the local axes; capsule / cylinder: ``size`` = (radius,
    half length) along the local z axis; mesh: ``vertices`` (n, 3) of a convex piece, already in the
    body frame (``pos`` = 0, ``rot`` = identity). ``role`` only names the geom (leg, seat, ...);
    contact rules never read it, they look at the shape.
    """

    kind: PartKind
    size: tuple[float, ...] = ()
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rot: np.ndarray = field(default_factory=lambda: np.eye(3))
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    role: str = "part"

    def __post_init__(self) -> None:
        self.pos = np.asarray(self.pos, dtype=float).reshape(3)
        self.rot = np.asarray(self.rot, dtype=float).reshape(3, 3)
        self.size = tuple(float(s) for s in self.size)

    # -- geometry -------------------------------------------------------------------------------
    def volume(self) -> float:
        if self.kind == "box":
            return 8.0 * float(np.prod(self.size))
        if self.kind == "capsule":
            r, h = self.size
            return float(np.pi * r * r * 2 * h + 4.0 / 3.0 * np.pi * r**3)
        if self.kind == "cylinder":
            r, h = self.size
            return float(np.pi * r * r * 2 * h)
        import trimesh

        return float(trimesh.convex.convex_hull(self.vertices).volume)

    def axis(self) -> np.ndarray:
        """The local z axis in the body frame (capsule / cylinder axis)."""
        return self.rot[:, 2].copy()

    def corners(self) -> np.ndarray:
        """Box corners in the body frame."""
        sx, sy, sz = self.size
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
        return self.pos + (signs * [sx, sy, sz]) @ self.rot.T

    def min_z(self) -> float:
        """Lowest point of the part (exact for primitives), used to put objects on the floor."""
        if self.kind == "box":
            return float(self.corners()[:, 2].min())
        if self.kind == "mesh":
            return float(self.vertices[:, 2].min())
        r, h = self.size
        a = self.axis()
        ends_z = self.pos[2] + np.array([h, -h]) * a[2]
        if self.kind == "capsule":
            return float(ends_z.min() - r)
        return float(ends_z.min() - r * np.sqrt(max(0.0, 1.0 - a[2] ** 2)))

    def bounds(self) -> np.ndarray:
        m = self.to_trimesh()
        return np.array(m.bounds)

    def translated(self, d: np.ndarray) -> "Part":
        d = np.asarray(d, dtype=float)
        verts = None if self.vertices is None else self.vertices + d
        return Part(self.kind, self.size, self.pos + d, self.rot, verts, self.faces, self.role)

    # -- meshes ---------------------------------------------------------------------------------
    def to_manifold(self):
        import manifold3d as m3

        if self.kind == "box":
            man = m3.Manifold.cube(tuple(2 * s for s in self.size), center=True)
        elif self.kind == "cylinder":
            r, h = self.size
            man = m3.Manifold.cylinder(2 * h, r, r, SEGMENTS, center=True)
        elif self.kind == "capsule":
            r, h = self.size
            sph = m3.Manifold.sphere(r, SEGMENTS)
            man = m3.Manifold.batch_hull([sph.translate((0, 0, -h)), sph.translate((0, 0, h))])
        else:
            return m3.Manifold.hull_points(np.asarray(self.vertices, dtype=np.float64))
        affine = np.concatenate([self.rot, self.pos[:, None]], axis=1)
        return man.transform(affine)

    def to_trimesh(self):
        return manifold_to_trimesh(self.to_manifold())


@dataclass
class BodySpec:
    """A rigid body of the object: its parts (in this body's frame) and how it joins its parent.

    ``joint`` is None for the root of a fixed object, ``{"type": "free", "name": ...}`` for a free
    root, or a hinge ``{"type": "hinge", "name", "axis", "range", "stiffness", "damping",
    "springref"}``; ``pos`` is the body origin in the parent frame (all bodies are unrotated).
    """

    name: str
    parts: list[Part]
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    parent: str | None = None
    joint: dict[str, Any] | None = None
    mass: float | None = None


@dataclass
class ObjectSpec:
    """Everything needed to write one object's folder."""

    set: str
    name: str
    kind: str
    family: str
    params: dict[str, Any]
    mass: float
    friction: float
    bodies: list[BodySpec]
    # Imported objects carry their own visual mesh (vertices, faces) in the object frame; generated
    # objects leave it None and get the manifold union of their parts.
    visual: tuple[np.ndarray, np.ndarray] | None = None
    # Bodies that may carry contact candidates (None: all). The dishwasher's are on its door only.
    contact_bodies: list[str] | None = None

    def body(self, name: str) -> BodySpec:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)

    def body_world_pos(self, name: str) -> np.ndarray:
        """Origin of a body in the object frame at the rest configuration (all joints at 0)."""
        b = self.body(name)
        pos = np.array(b.pos, dtype=float)
        while b.parent is not None:
            b = self.body(b.parent)
            pos = pos + b.pos
        return pos

    def world_parts(self) -> list[Part]:
        """All parts in the object frame at rest."""
        out = []
        for b in self.bodies:
            off = self.body_world_pos(b.name)
            out.extend(p.translated(off) for p in b.parts)
        return out


# ---------------------------------------------------------------------------------------------
# Rotations
# ---------------------------------------------------------------------------------------------


def rot_axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    C = 1 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


def rot_z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation whose local z axis points along ``direction`` (for capsules between two points)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    s = np.linalg.norm(v)
    if s < 1e-12:
        return np.eye(3) if d[2] > 0 else rot_axis_angle([1, 0, 0], np.pi)
    return rot_axis_angle(v / s, float(np.arctan2(s, d @ z)))


def segment_part(kind: PartKind, a: np.ndarray, b: np.ndarray, radius: float, role: str) -> Part:
    """A capsule or cylinder from point a to point b (its ends' centres)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return Part(kind, (radius, np.linalg.norm(b - a) / 2), (a + b) / 2, rot_z_to(b - a), role=role)


def box_between(a: np.ndarray, b: np.ndarray, half_w: float, half_t: float, role: str,
                width_dir: np.ndarray = (0.0, 1.0, 0.0)) -> Part:
    """A box whose local z axis runs from a to b; local x ~ ``width_dir`` projected off the axis."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    z = (b - a) / np.linalg.norm(b - a)
    x = np.asarray(width_dir, float) - (np.asarray(width_dir, float) @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    rot = np.stack([x, y, z], axis=1)
    return Part("box", (half_w, half_t, np.linalg.norm(b - a) / 2), (a + b) / 2, rot, role=role)


# ---------------------------------------------------------------------------------------------
# Meshes
# ---------------------------------------------------------------------------------------------


def manifold_to_trimesh(man):
    import trimesh

    mesh = man.to_mesh()
    verts = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    faces = np.asarray(mesh.tri_verts, dtype=np.int64)
    return trimesh.Trimesh(verts, faces, process=False)


def union_mesh(parts: list[Part]):
    """Watertight union of parts as a canonical trimesh (same input -> same bytes)."""
    import manifold3d as m3

    mans = [p.to_manifold() for p in parts]
    man = m3.Manifold.batch_boolean(mans, m3.OpType.Add) if len(mans) > 1 else mans[0]
    # coplanar overlaps can leave coincident but distinct vertices (slivers); collapsing edges
    # shorter than 1 um removes them so that the canonical (merged) mesh stays watertight
    man = man.simplify(1e-6)
    return canonical_mesh(manifold_to_trimesh(man))


def canonical_mesh(mesh, decimals: int = 7):
    """Round, merge and sort vertices and faces so that equal geometry gives equal bytes.

    Boolean kernels may order their output differently between runs or thread counts; sorting
    makes ``mesh.obj`` (and so the content hash) a function of the geometry only.
    """
    import trimesh

    verts = np.round(np.asarray(mesh.vertices, dtype=np.float64), decimals) + 0.0  # no -0.0
    faces = np.asarray(mesh.faces, dtype=np.int64)
    uniq, inverse = np.unique(verts, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    # drop faces that collapsed when vertices merged
    ok = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces = faces[ok]
    # rotate each face so its smallest index comes first (keeps the winding), then sort faces
    first = np.argmin(faces, axis=1)
    idx = (first[:, None] + np.arange(3)[None, :]) % 3
    faces = np.take_along_axis(faces, idx, axis=1)
    faces = np.unique(faces, axis=0)
    return trimesh.Trimesh(uniq, faces, process=False)
