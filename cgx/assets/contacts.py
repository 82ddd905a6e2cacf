"""Contact candidates: where on an object the end-effector should be guided to touch.

The paper runs a general-purpose grasping algorithm on each mesh (shape decomposition into boxes and
cylinders, then grasps on them) and keeps 25 points per object; uniform surface sampling is kept
for boxes only, because on non-convex furniture it puts most points where a hook cannot act. This
module does the same in three stages, on any object, with no per-object hand placement:

1. proposals
   - shape rules on known primitives (a generator's boxes / capsules / cylinders): bars whose
     cross-section fits the hook's width window get points at several heights all around (chair
     legs, handles); plates get points along their thin edges (seat edges, backrest top) and, when
     upright, on their broad faces (backrests, door panels: something to push);
   - antipodal sampling on arbitrary meshes: area-weighted surface samples, a ray into the surface
     to the opposite side, kept when the width is inside the window and the opposite normal lies in
     the friction cone (so a hook or pinch across that section is feasible). Imported meshes rely on
     this alone;
2. filters for non-prehensile use: on the surface (within 1 mm of the watertight visual mesh),
   inside the end-effector's height band, normal not facing the floor, free space along the normal
   (the hook must get there);
3. a score (graspable features over flat faces, a bonus for facing outwards) and score-weighted
   farthest-point sampling down to ``count`` (25), which spreads points over the object.

Everything is seeded and deterministic. Points are returned in the frame of the body they lie on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cgx.assets.geometry import ObjectSpec, Part

# trimesh (about 2 s to import) is imported in the functions that sample on meshes: only building a set does.

# Scores of proposal kinds. Features a hook can catch (bars, edges, antipodal sections) beat broad
# faces, which are only good for pushing.
SCORE_BAR = 1.0  # a section the hook can wrap: legs, rails, handles
SCORE_ANTIPODAL = 0.85  # a section of fitting width found on a mesh
SCORE_EDGE = 0.7  # a plate's thin edge
SCORE_FACE = 0.35

ON_SURFACE_TOL = 1e-3  # m; the contract's tolerance is 2 mm
NORMAL_MIN_Z = -0.2  # "not facing the floor": normals at most ~12 degrees below horizontal
BAR_FRACTIONS = np.linspace(0.1, 0.9, 9)  # along a bar's length
EDGE_SPACING = 0.03  # m between proposals along a plate edge / face grid
PART_DECAY = 0.8  # per pick from the same part, in the final selection
MIN_BAR_LENGTH = 0.08  # m: a bar shorter than this gives the hook nothing to hold
MIN_SEPARATION = 0.035  # m: selected candidates closer than this only when nothing else is left


@dataclass
class Proposals:
    points: np.ndarray  # (n, 3) in the object frame at rest
    normals: np.ndarray  # (n, 3) unit, outward
    bodies: np.ndarray  # (n,) str
    scores: np.ndarray  # (n,)
    groups: np.ndarray | None = None  # (n,) int: the part a proposal came from (-1: mesh samples)

    def __post_init__(self) -> None:
        if self.groups is None:
            self.groups = np.full(len(self.points), -1, dtype=np.int64)

    @staticmethod
    def empty() -> "Proposals":
        return Proposals(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype="<U32"), np.zeros(0))

    @staticmethod
    def concat(items: list["Proposals"]) -> "Proposals":
        items = [i for i in items if len(i.points)]
        if not items:
            return Proposals.empty()
        return Proposals(
            np.concatenate([i.points for i in items]),
            np.concatenate([i.normals for i in items]),
            np.concatenate([i.bodies.astype("<U32") for i in items]),
            np.concatenate([i.scores for i in items]),
            np.concatenate([i.groups for i in items]),
        )

    def take(self, mask) -> "Proposals":
        return Proposals(self.points[mask], self.normals[mask], self.bodies[mask], self.scores[mask],
                         self.groups[mask])


def _props(points, normals, body, score) -> Proposals:
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    n = len(points)
    return Proposals(points, normals, np.full(n, body, dtype="<U32"), np.full(n, float(score)))


# ---------------------------------------------------------------------------------------------
# 1a. Shape rules on primitives
# ---------------------------------------------------------------------------------------------


def _grid(length: float, spacing: float, margin: float) -> np.ndarray:
    """Positions in [-length/2 + margin, length/2 - margin] about ``spacing`` apart (>= 1)."""
    usable = max(0.0, length - 2 * margin)
    k = max(1, int(np.floor(usable / spacing)) + 1)
    return np.zeros(1) if k == 1 else np.linspace(-usable / 2, usable / 2, k)


def box_face_samples(part: Part, faces: list[tuple[int, int]], spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Grid points on the given faces (axis, sign) of a box part, in the part's parent frame."""
    pts, nrm = [], []
    h = np.asarray(part.size)
    for axis, sign in faces:
        u, v = [a for a in range(3) if a != axis]
        gu = _grid(2 * h[u], spacing, min(0.01, h[u] / 2))
        gv = _grid(2 * h[v], spacing, min(0.01, h[v] / 2))
        uu, vv = np.meshgrid(gu, gv, indexing="ij")
        local = np.zeros((uu.size, 3))
        local[:, u], local[:, v], local[:, axis] = uu.ravel(), vv.ravel(), sign * h[axis]
        n = np.zeros(3)
        n[axis] = sign
        pts.append(part.pos + local @ part.rot.T)
        nrm.append(np.repeat((part.rot @ n)[None], len(local), axis=0))
    return np.concatenate(pts), np.concatenate(nrm)


def primitive_proposals(part: Part, body: str, width: tuple[float, float]) -> Proposals:
    """Shape-rule proposals for one primitive (points in the part's body frame)."""
    wmin, wmax = width
    if part.kind == "mesh":
        return mesh_part_proposals(part, body, width)
    if part.kind in ("capsule", "cylinder"):
        r, h = part.size
        if not (wmin <= 2 * r <= wmax) or h < r:
            return Proposals.empty()
        ax = part.axis()
        # two unit vectors perpendicular to the axis; the first as horizontal as possible
        e1 = np.cross(ax, [0.0, 0.0, 1.0])
        if np.linalg.norm(e1) < 1e-6:
            e1 = np.array([1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(ax, e1)
        ang = np.arange(8) * np.pi / 4
        dirs = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
        ts = (BAR_FRACTIONS - 0.5) * 2 * h
        pts = part.pos + ts[:, None, None] * ax + r * dirs[None]
        nrm = np.broadcast_to(dirs[None], pts.shape)
        return _props(pts, nrm, body, SCORE_BAR)
    # box
    d = 2 * np.asarray(part.size)
    order = np.argsort(d, kind="stable")  # small, middle, long
    small, mid, long_ = d[order]
    if wmin <= mid <= wmax and long_ >= max(3 * mid, MIN_BAR_LENGTH):
        # a bar (leg, rail, post): points all around its section at several positions along it
        la = order[2]
        pts, nrm = [], []
        for axis in order[:2]:
            for sign in (-1, 1):
                n = np.zeros(3)
                n[axis] = sign
                local = np.zeros((len(BAR_FRACTIONS), 3))
                local[:, la] = (BAR_FRACTIONS - 0.5) * d[la]
                local[:, axis] = sign * d[axis] / 2
                pts.append(part.pos + local @ part.rot.T)
                nrm.append(np.repeat((part.rot @ n)[None], len(local), axis=0))
        return _props(np.concatenate(pts), np.concatenate(nrm), body, SCORE_BAR)
    if wmin <= small <= wmax and mid > wmax:
        # a plate: its thin edges are features; upright broad faces are something to push
        ta = order[0]
        edges = [(a, s) for a in order[1:] for s in (-1, 1)]
        pe, ne = box_face_samples(part, edges, EDGE_SPACING)
        out = [_props(pe, ne, body, SCORE_EDGE)]
        broad_n = part.rot[:, ta]
        if abs(broad_n[2]) < 0.5:
            pf, nf = box_face_samples(part, [(ta, -1), (ta, 1)], 2 * EDGE_SPACING)
            out.append(_props(pf, nf, body, SCORE_FACE))
        return Proposals.concat(out)
    if small <= wmax:
        return Proposals.empty()  # a small block (a standoff, a bracket): nothing to aim at
    # a bulky block: its faces, as for boxes
    faces = [(a, s) for a in range(3) for s in (-1, 1)]
    pf, nf = box_face_samples(part, faces, 2 * EDGE_SPACING)
    return _props(pf, nf, body, SCORE_FACE)


def mesh_part_proposals(part: Part, body: str, width: tuple[float, float], n: int = 600) -> Proposals:
    """A convex mesh piece (a generator's non-primitive part, or a convex-decomposition piece of an
    imported mesh) is fitted with its oriented bounding box and treated by the box rules: a bar
    gets points on the faces around its long axis, a plate on its rim; bulky pieces get nothing
    here (antipodal sampling covers them). Samples are on the piece's own hull surface."""
    import trimesh

    wmin, wmax = width
    hull = trimesh.convex.convex_hull(part.vertices)
    to_origin, ext = trimesh.bounds.oriented_bounds(hull)
    axes = np.linalg.inv(to_origin)[:3, :3]  # columns: OBB axes in the body frame
    order = np.argsort(ext, kind="stable")
    small, mid, long_ = ext[order]
    # evenly spread deterministic samples: a fixed-seed stream per piece size
    rng = np.random.default_rng(len(hull.vertices))
    pts, nrm = surface_samples(hull, n, rng)
    if wmin <= mid <= wmax and long_ >= max(3 * mid, MIN_BAR_LENGTH):
        keep = np.abs(nrm @ axes[:, order[2]]) < 0.3
        return _props(pts[keep], nrm[keep], body, SCORE_BAR)
    if wmin <= small <= wmax and mid > wmax:
        keep = np.abs(nrm @ axes[:, order[0]]) < 0.3
        return _props(pts[keep], nrm[keep], body, SCORE_EDGE)
    return Proposals.empty()


# ---------------------------------------------------------------------------------------------
# 1b. Antipodal sampling on arbitrary meshes
# ---------------------------------------------------------------------------------------------


def surface_samples(mesh, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform samples on a triangle mesh, with their face normals."""
    tri = np.asarray(mesh.triangles)
    area = np.asarray(mesh.area_faces)
    if area.sum() <= 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    face = rng.choice(len(tri), size=n, p=area / area.sum())
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[face]
    pts = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    return pts, np.asarray(mesh.face_normals)[face]


def first_hits(mesh, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance to the first hit of each ray (inf if none) and the hit face (-1 if none)."""
    dist = np.full(len(origins), np.inf)
    face = np.full(len(origins), -1)
    if len(origins) == 0:
        return dist, face
    loc, ray, tri = mesh.ray.intersects_location(origins, dirs, multiple_hits=False)
    if len(ray):
        d = np.linalg.norm(loc - origins[ray], axis=1)
        # keep the closest hit per ray (the intersector may return more than one)
        order = np.lexsort((d, ray))
        ray, d, tri = ray[order], d[order], tri[order]
        first = np.r_[True, ray[1:] != ray[:-1]]
        dist[ray[first]], face[ray[first]] = d[first], tri[first]
    return dist, face


def antipodal_proposals(mesh, body: str, n: int, width: tuple[float, float], mu: float,
                        rng: np.random.Generator) -> Proposals:
    """Surface points whose inward ray meets an opposite face inside the width window and cone."""
    pts, nrm = surface_samples(mesh, n, rng)
    if len(pts) == 0:
        return Proposals.empty()
    eps = 1e-5
    dist, face = first_hits(mesh, pts - eps * nrm, -nrm)
    w = dist + eps
    ok = (face >= 0) & (w >= width[0]) & (w <= width[1])
    cos_cone = np.cos(np.arctan(mu))
    n_opp = np.asarray(mesh.face_normals)[np.where(face >= 0, face, 0)]
    ok &= np.einsum("ij,ij->i", n_opp, nrm) <= -cos_cone  # the far side faces back: inside the cone
    return _props(pts[ok], nrm[ok], body, SCORE_ANTIPODAL)


# ---------------------------------------------------------------------------------------------
# 2. Filters, 3. score and selection
# ---------------------------------------------------------------------------------------------


def filter_proposals(p: Proposals, mesh, band: tuple[float, float], free_space: float) -> Proposals:
    """Keep proposals on the surface, in the height band, not facing the floor, with free space."""
    keep = (p.points[:, 2] >= band[0]) & (p.points[:, 2] <= band[1]) & (p.normals[:, 2] >= NORMAL_MIN_Z)
    p = p.take(keep)
    if len(p.points) == 0:
        return p
    # on the surface of the watertight union (drops rule points buried inside other parts)
    import trimesh

    _, dist, _ = trimesh.proximity.closest_point(mesh, p.points)
    p = p.take(dist <= ON_SURFACE_TOL)
    if len(p.points) == 0:
        return p
    # free space along the normal: nothing of the object within free_space in front of the point
    start = 1e-3
    d, _ = first_hits(mesh, p.points + start * p.normals, p.normals)
    return p.take(d > free_space)


def outward_bonus(points: np.ndarray, normals: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """In [0.75, 1]: horizontal normals pointing away from the object's vertical axis score higher,
    they are the ones a robot standing outside can reach."""
    r = points[:, :2] - centre[:2]
    r /= np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-9)
    nh = normals[:, :2]
    return 0.75 + 0.25 * np.clip(np.einsum("ij,ij->i", r, nh), 0.0, 1.0)


def weighted_fps(points: np.ndarray, scores: np.ndarray, k: int, groups: np.ndarray | None = None,
                 decay: float = 1.0, min_sep: float = 0.0) -> np.ndarray:
    """Score-weighted farthest-point sampling: start at the best score, then repeatedly take the
    point maximising score x distance to the chosen set. With ``groups`` and ``decay`` < 1, each
    pick from a group multiplies that group's scores by ``decay``, so candidates spread over the
    object's parts (a long door edge does not crowd out its handle). Deterministic."""
    n = len(points)
    if n <= k:
        return np.arange(n)
    groups = np.zeros(n, dtype=np.int64) if groups is None else np.asarray(groups)
    _, gid = np.unique(groups, return_inverse=True)
    weight = np.ones(gid.max() + 1)
    chosen = [int(np.argmax(scores))]
    weight[gid[chosen[0]]] *= decay
    mind = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(k - 1):
        gain = scores * weight[gid] * mind
        gain = np.where(mind < min_sep, gain * 1e-6, gain)
        i = int(np.argmax(gain))
        chosen.append(i)
        weight[gid[i]] *= decay
        mind = np.minimum(mind, np.linalg.norm(points - points[i], axis=1))
    return np.array(chosen)


@dataclass
class Candidates:
    """The selected candidates: points / normals in the frame of ``bodies[i]``."""

    points: np.ndarray
    normals: np.ndarray
    bodies: np.ndarray
    scores: np.ndarray


def _finish(p: Proposals, spec: ObjectSpec, count: int) -> Candidates:
    if len(p.points) < count:
        raise ValueError(f"{spec.set}/{spec.name}: only {len(p.points)} contact candidates survive the filters "
                         f"(need {count})")
    centre = np.zeros(3)
    scores = p.scores * outward_bonus(p.points, p.normals, centre)
    idx = weighted_fps(p.points, scores, count, p.groups, PART_DECAY, MIN_SEPARATION)
    pts = p.points[idx].copy()
    for b in np.unique(p.bodies[idx]):
        sel = p.bodies[idx] == b
        pts[sel] -= spec.body_world_pos(str(b))
    return Candidates(pts, p.normals[idx].copy(), p.bodies[idx].astype(str), scores[idx])


def uniform_candidates(spec: ObjectSpec, mesh, ccfg, seed: int) -> Candidates:
    """Uniform samples on the visible surface (never faces looking at the floor), spread by
    farthest-point sampling so the candidates cover it evenly. The paper's choice for boxes (after
    Dadiotis et al.), and its naive baseline for furniture (``contacts.source: uniform``)."""
    rng = np.random.default_rng(seed)
    pts, nrm = surface_samples(mesh, 4000, rng)
    vis = nrm[:, 2] > -0.5
    p = _props(pts[vis], nrm[vis], "object", 1.0)
    keep = (p.points[:, 2] >= ccfg.height_band[0]) & (p.points[:, 2] <= ccfg.height_band[1])
    p = p.take(keep)
    if len(spec.bodies) > 1:
        p.bodies = _nearest_body(spec, p.points, [b.name for b in spec.bodies])
        p = p.take(np.isin(p.bodies, spec.contact_bodies or [b.name for b in spec.bodies]))
    if len(p.points) < ccfg.count:
        raise ValueError(f"{spec.set}/{spec.name}: too little visible surface in the height band")
    # plain (unweighted) FPS from a random start: even coverage of the faces
    start = int(rng.integers(len(p.points)))
    order = np.r_[start, np.delete(np.arange(len(p.points)), start)]
    q = p.take(order)
    idx = weighted_fps(q.points, np.r_[2.0, np.ones(len(q.points) - 1)], ccfg.count)
    pts = q.points[idx].copy()
    for b in np.unique(q.bodies[idx]):
        pts[q.bodies[idx] == b] -= spec.body_world_pos(str(b))
    return Candidates(pts, q.normals[idx], q.bodies[idx].astype(str), q.scores[idx])


def object_candidates(spec: ObjectSpec, mesh, ccfg, seed: int, contact_bodies: list[str] | None = None,
                      antipodal: bool | None = None) -> Candidates:
    """The general algorithm. ``mesh``: the watertight object mesh at rest (object frame).

    ``contact_bodies`` restricts where candidates may lie (the dishwasher's door); by default every
    body. Antipodal sampling runs when some part is not a known primitive (imports, mesh parts) or
    when ``antipodal`` says so.
    """
    rng = np.random.default_rng(seed)
    width = tuple(ccfg.width)
    bodies = contact_bodies or [b.name for b in spec.bodies]
    props = []
    has_mesh = False
    for b in spec.bodies:
        if b.name not in bodies:
            continue
        off = spec.body_world_pos(b.name)
        for part in b.parts:
            has_mesh |= part.kind == "mesh"
            pp = primitive_proposals(part, b.name, width)
            pp.points = pp.points + off
            pp.groups = np.full(len(pp.points), len(props), dtype=np.int64)
            props.append(pp)
    if antipodal or (antipodal is None and (has_mesh or not any(len(p.points) for p in props))):
        ap = antipodal_proposals(mesh, bodies[0], ccfg.antipodal_samples, width, ccfg.friction_coefficient, rng)
        if len(spec.bodies) > 1:
            ap.bodies = _nearest_body(spec, ap.points, [b.name for b in spec.bodies])
            ap = ap.take(np.isin(ap.bodies, bodies))
        props.append(ap)
    p = filter_proposals(Proposals.concat(props), mesh, tuple(ccfg.height_band), ccfg.free_space)
    p.scores = p.scores * hinge_leverage(spec, p)
    return _finish(p, spec, ccfg.count)


def hinge_leverage(spec: ObjectSpec, p: Proposals) -> np.ndarray:
    """For points on hinged bodies: in [0.2, 1], how much a push or pull along the normal turns the
    joint (the moment arm |((x - o) x n) . axis|, relative to the best). A door's side edges, whose
    normals run along the hinge, are useless for opening it; its handle and upper panel are not."""
    out = np.ones(len(p.points))
    for b in spec.bodies:
        if not b.joint or b.joint.get("type") != "hinge":
            continue
        sel = p.bodies == b.name
        if not np.any(sel):
            continue
        o = spec.body_world_pos(b.name)
        axis = np.asarray(b.joint["axis"], dtype=float)
        arm = np.abs(np.cross(p.points[sel] - o, p.normals[sel]) @ axis)
        out[sel] = 0.2 + 0.8 * arm / max(arm.max(), 1e-9)
    return out


def _nearest_body(spec: ObjectSpec, points: np.ndarray, bodies: list[str]) -> np.ndarray:
    import trimesh

    from cgx.assets.geometry import union_mesh

    dists = []
    for name in bodies:
        m = union_mesh(spec.body(name).parts).apply_translation(spec.body_world_pos(name))
        dists.append(trimesh.proximity.closest_point(m, points)[1])
    return np.array(bodies, dtype="<U32")[np.argmin(np.stack(dists), axis=0)]
