"""Import of user meshes (OBJ, STL, GLB/GLTF, PLY) as objects of an asset set.

Each input PATH is one object: a mesh file (possibly with several parts, as GLB scenes or OBJ
groups have) or a folder whose mesh files are the parts of one object (as furniture datasets ship
them). The pipeline: load -> clean (merge vertices, drop degenerate and duplicate faces) -> fix the
up axis -> scale (to a height or by a factor) -> put on the floor, centred -> collision as convex
pieces (a part that is already convex is its own hull; others go through CoACD) -> the same
outputs and contact candidates as generated objects (cgx.assets.library.write_object).

Bad input is a :class:`CgxError` naming the file and the reason; nothing is written to the set
unless every object succeeds (the set is copied to a temporary folder, extended, then swapped in).
"""

from __future__ import annotations

import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cgx.errors import CgxError

# trimesh (about 2 s to import), coacd and MuJoCo are imported in the functions that need them: only
# importing user meshes does.

MESH_SUFFIXES = (".obj", ".stl", ".glb", ".gltf", ".ply")
MIN_THICKNESS = 0.002  # m: thinner convex pieces are padded (MuJoCo rejects coplanar hulls)
CONVEX_TOL = 0.98  # a piece whose volume is >= this fraction of its hull's is treated as convex


@dataclass
class ImportOptions:
    height: float | None = None
    scale: float | None = None
    up: str = "z"
    mass: float = 3.0
    kind: str = "chair"
    friction: float = 0.8
    threshold: float = 0.05  # CoACD concavity threshold
    max_hulls: int = 24


def _label(path: Path) -> str:
    return str(path)


def load_parts(path: Path) -> list[tuple[str, "object"]]:
    """(label, trimesh.Trimesh) for every part of one object; CgxError for bad input."""
    import trimesh

    path = Path(path)
    if not path.exists():
        raise CgxError(f"{path}: no such file or folder")
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
        if not files:
            raise CgxError(f"{path}: folder has no mesh files ({', '.join(s[1:].upper() for s in MESH_SUFFIXES)})")
    else:
        files = [path]
    out = []
    for f in files:
        if f.suffix.lower() not in MESH_SUFFIXES:
            raise CgxError(f"{f}: not a mesh file (supported: {', '.join(s[1:].upper() for s in MESH_SUFFIXES)})")
        try:
            loaded = trimesh.load(str(f), process=False)
        except Exception as err:  # trimesh raises many types on garbage input
            raise CgxError(f"{f}: not a mesh ({err.__class__.__name__}: {str(err).strip()[:120] or 'unreadable'})") from None
        if isinstance(loaded, trimesh.Scene):
            geoms = list(loaded.dump()) if len(loaded.geometry) else []
        else:
            geoms = [loaded]
        meshes = [g for g in geoms if isinstance(g, trimesh.Trimesh)]
        if geoms and not meshes:
            raise CgxError(f"{f}: empty mesh (no triangles, only points or lines)")
        if sum(len(m.vertices) for m in meshes) == 0:
            # trimesh returns an empty mesh for bytes it cannot parse
            raise CgxError(f"{f}: not a mesh (nothing readable as {f.suffix[1:].upper()})")
        if sum(len(m.faces) for m in meshes) == 0:
            raise CgxError(f"{f}: empty mesh (no triangles)")
        cleaned = []
        for i, m in enumerate(meshes):
            if not np.all(np.isfinite(m.vertices)):
                raise CgxError(f"{f}: mesh has non-finite vertex coordinates")
            m = clean(m)
            if len(m.faces):
                cleaned.append((f"{f}" + (f"[{i}]" if len(meshes) > 1 else ""), m))
        if not cleaned:
            raise CgxError(f"{f}: degenerate mesh (every triangle has zero area)")
        allv = np.concatenate([m.vertices for _, m in cleaned])
        if _thickness(allv) <= 1e-6 * max(np.ptp(allv, axis=0).max(), 1e-12):
            raise CgxError(f"{f}: degenerate mesh (flat: no volume)")
        out.extend(cleaned)
    return out


def clean(mesh):
    """Merge duplicate vertices, drop zero-area and duplicate faces and unused vertices."""
    import trimesh

    m = trimesh.Trimesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces), process=True,
                        validate=True)
    m.update_faces(m.nondegenerate_faces(height=1e-12))
    m.update_faces(m.unique_faces())
    m.remove_unreferenced_vertices()
    if len(m.faces) and m.is_watertight:
        m.fix_normals()
    return m


def _thickness(points: np.ndarray) -> float:
    """Smallest extent of the points' principal axes (0 for a flat set)."""
    c = points - points.mean(axis=0)
    if len(c) < 3:
        return 0.0
    _, s, vt = np.linalg.svd(c, full_matrices=False)
    proj = c @ vt.T
    return float(np.ptp(proj, axis=0).min()) if proj.shape[1] == 3 else 0.0


def up_rotation(up: str) -> np.ndarray:
    if up == "z":
        return np.eye(3)
    if up == "y":  # y up -> z up: (x, y, z) -> (x, -z, y)
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    raise CgxError(f"--up {up!r}: must be y or z")


def place(parts: list, opts: ImportOptions, label: str) -> tuple[list, float]:
    """Rotate to z up, scale, centre the footprint at the origin and put the lowest point at z = 0."""
    R = up_rotation(opts.up)
    verts = [m.vertices @ R.T for _, m in parts]
    allv = np.concatenate(verts)
    h = float(np.ptp(allv[:, 2]))
    if opts.height is not None and opts.scale is not None:
        raise CgxError("--height and --scale: give one of them, not both")
    if opts.height is not None:
        if not opts.height > 0:
            raise CgxError(f"--height {opts.height}: must be positive")
        if h <= 0:
            raise CgxError(f"{label}: degenerate mesh (zero height along the up axis {opts.up})")
        s = opts.height / h
    elif opts.scale is not None:
        if not opts.scale > 0:
            raise CgxError(f"--scale {opts.scale}: must be positive")
        s = opts.scale
    else:
        s = 1.0
    lo, hi = allv.min(axis=0) * s, allv.max(axis=0) * s
    shift = -np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    out = []
    import trimesh

    for (name, m), v in zip(parts, verts):
        out.append((name, trimesh.Trimesh(v * s + shift, m.faces, process=False)))
    return out, s


def convex_pieces(mesh, opts: ImportOptions) -> list[np.ndarray]:
    """Vertex arrays of convex pieces covering the mesh: connected components that are convex are
    their own hull; the others are decomposed with CoACD (seeded, deterministic)."""
    pieces = []
    for comp in mesh.split(only_watertight=False) or [mesh]:
        if len(comp.faces) < 4:
            continue
        hull = _safe_hull(comp.vertices)
        if hull is None:  # let MuJoCo's own check say why the piece is unusable
            pieces.append(np.asarray(comp.vertices, dtype=np.float64))
            continue
        if comp.is_watertight and comp.volume >= CONVEX_TOL * hull.volume:
            pieces.append(np.asarray(hull.vertices))
            continue
        import coacd

        coacd.set_log_level("error")
        res = coacd.run_coacd(coacd.Mesh(np.asarray(comp.vertices), np.asarray(comp.faces)),
                              threshold=opts.threshold, max_convex_hull=opts.max_hulls, seed=0,
                              preprocess_resolution=30, mcts_iterations=60)
        for v, _ in res:
            if len(v) >= 4:
                pieces.append(np.asarray(v, dtype=np.float64))
    return [thicken(v) for v in pieces]


def _safe_hull(points: np.ndarray):
    import trimesh

    try:
        return trimesh.convex.convex_hull(points)
    except Exception:  # qhull fails on flat input
        return None


def thicken(points: np.ndarray) -> np.ndarray:
    """Pad a flat convex piece to MIN_THICKNESS along its thinnest principal axis."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    if vt.shape[0] < 3:
        return points
    n = vt[2]
    t = float(np.ptp((points - c) @ n))
    if t >= MIN_THICKNESS:
        return points
    pad = (MIN_THICKNESS - t) / 2
    return np.concatenate([points + pad * n, points - pad * n])


def check_piece(points: np.ndarray, label: str) -> None:
    """MuJoCo must accept the convex piece as a mesh (it rejects colocated or coplanar points)."""
    import mujoco

    verts = " ".join(f"{x:.9g}" for x in np.asarray(points, dtype=np.float64).ravel())
    xml = (f'<mujoco><asset><mesh name="m" vertex="{verts}"/></asset><worldbody><body><freejoint/>'
           f'<geom type="mesh" mesh="m" mass="1"/></body></worldbody></mujoco>')
    try:
        mujoco.MjModel.from_xml_string(xml)
    except Exception as err:
        msg = str(err).strip().splitlines()[0] if str(err).strip() else err.__class__.__name__
        raise CgxError(f"{label}: MuJoCo rejects a part: {msg.removeprefix('Error: ')}") from None


def object_spec_from_paths(path: Path, set_name: str, name: str, opts: ImportOptions):
    """Load, clean, place and decompose one object; returns its ObjectSpec."""
    from cgx.assets.geometry import BodySpec, ObjectSpec, Part

    if not opts.mass > 0:
        raise CgxError(f"--mass {opts.mass}: must be positive")
    parts = load_parts(path)
    placed, s = place(parts, opts, _label(path))
    pieces = []
    for label, m in placed:
        for v in convex_pieces(m, opts):
            check_piece(v, label)
            pieces.append(Part("mesh", vertices=v, role="hull"))
    if not pieces:
        raise CgxError(f"{path}: degenerate mesh (no convex piece with volume)")
    verts, faces, off = [], [], 0
    for _, m in placed:
        verts.append(np.asarray(m.vertices))
        faces.append(np.asarray(m.faces) + off)
        off += len(m.vertices)
    visual = (np.concatenate(verts), np.concatenate(faces))
    path = Path(path)
    sources = sorted(p.name for p in path.iterdir() if p.suffix.lower() in MESH_SUFFIXES) if path.is_dir() else [path.name]
    params = {"source": sources, "scale": float(s), "up": opts.up, "parts": len(placed), "hulls": len(pieces)}
    body = BodySpec("object", pieces, joint={"type": "free", "name": "object_free"})
    return ObjectSpec(set_name, name, opts.kind, "imported", params, float(opts.mass), opts.friction, [body],
                      visual=visual)


_NAME_OK = re.compile(r"[^A-Za-z0-9_.-]+")


def object_name(path: Path) -> str:
    p = Path(path)
    base = p.name if p.is_dir() else p.stem
    return _NAME_OK.sub("_", base).strip("._") or "object"


def import_objects(paths: list[Path], set_name: str, out: Path, ccfg, opts: ImportOptions,
                   name: str | None = None, progress: bool = True) -> list[dict]:
    """Import each PATH as one object into ``out/set_name``; all or nothing."""
    from cgx.assets import library

    if not paths:
        raise CgxError("import: give at least one mesh file or folder")
    if set_name in library.SET_NAMES:
        raise CgxError(f"--set {set_name}: a generated set (rebuilt by `cgx assets build`); "
                       f"import into a set of your own, e.g. --set my-{set_name}")
    if not _NAME_OK.sub("", set_name) == set_name or not set_name or set_name.startswith("."):
        raise CgxError(f"--set {set_name!r}: use letters, digits, '-', '_' and '.' only")
    if name is not None and len(paths) > 1:
        raise CgxError("--name: only with a single PATH (objects are named after their files otherwise)")
    if opts.kind not in ("chair", "box"):
        raise CgxError(f"--kind {opts.kind!r}: must be chair or box")
    names = [name or object_name(p) for p in paths]
    if name is not None and _NAME_OK.sub("_", name) != name:
        raise CgxError(f"--name {name!r}: use letters, digits, '-', '_' and '.' only")
    if len(set(names)) != len(names):
        raise CgxError(f"two inputs give the same object name {sorted(n for n in names if names.count(n) > 1)[0]!r}; use separate imports with --name")
    specs = [object_spec_from_paths(Path(p), set_name, n, opts) for p, n in zip(paths, names)]

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    final = out / set_name
    tmp = out / f".{set_name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        old = library.read_manifest(final) if final.exists() else None
        if final.exists() and old is None:
            raise CgxError(f"{final}: exists but is not an asset set (no manifest.json)")
        if final.exists():
            shutil.copytree(final, tmp)
        else:
            tmp.mkdir()
        entries = {e["name"]: e for e in (old or {}).get("objects", [])}
        for spec, p in zip(specs, paths):
            folder = tmp / spec.name
            if folder.exists():
                shutil.rmtree(folder)
            try:
                entries[spec.name] = library.write_object(spec, folder, ccfg)
            except ValueError as err:
                raise CgxError(f"{p}: {err}") from None
        library.write_manifest(tmp, set_name, list(entries.values()), None, {"imported": True})
        library.swap_into_place(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return [entries[s.name] for s in specs]
