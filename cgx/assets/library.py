"""Build, cache and load asset sets: the folders the sim loads objects from.

A set is a folder ``DIR/<set>/`` of object folders plus ``manifest.json``. Building is:
config -> :class:`ObjectSpec` per object (cheap, in this process) -> one worker task per object that
writes its folder (meshes, MJCF, candidates, preview) -> swap the finished set into place. The set
is built in a temporary sibling folder and renamed over the old one at the end, so a failed or
interrupted build never leaves a half-written set. The manifest records a hash of everything that
determines the outputs (the set's config, the contact config and the generator version); a build
whose hash matches a complete, unmodified set does nothing and says so.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import multiprocessing as mp
import os
import shutil
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from cgx.errors import CgxError

# The generators, trimesh (about 2 s to import) and MuJoCo are imported in the functions that build and
# check sets: loading a built set (the sim) and planning runs (the run identity) need none of them.

# Bump when a generator's output changes for the same config: cached sets are then rebuilt.
GENERATOR_VERSION = "2"

SET_NAMES = ("boxes", "chairs-procedural", "chairs-ikea-style", "dishwasher")
HASHED_FILES_EXCLUDE = {"meta.json", "preview.png"}


# ---------------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectAsset:
    set: str
    name: str
    dir: Path
    xml_path: Path
    mesh_path: Path
    points: np.ndarray
    normals: np.ndarray
    bodies: np.ndarray
    meta: dict

    @property
    def mass(self) -> float:
        return float(self.meta["mass"])

    @property
    def kind(self) -> str:
        return str(self.meta["kind"])


def load_object(folder: Path) -> ObjectAsset:
    folder = Path(folder)
    try:
        meta = json.loads((folder / "meta.json").read_text())
        with np.load(folder / "contacts.npz", allow_pickle=False) as z:
            points, normals, bodies = z["points"], z["normals"], z["bodies"]
    except (OSError, ValueError, KeyError) as err:
        raise CgxError(f"{folder}: broken asset folder ({err.__class__.__name__}: {err})") from None
    return ObjectAsset(meta["set"], meta["name"], folder, folder / "object.xml", folder / "mesh.obj",
                       points, normals, bodies.astype(str), meta)


def read_manifest(set_dir: Path) -> dict | None:
    try:
        return json.loads((Path(set_dir) / "manifest.json").read_text())
    except (OSError, ValueError):
        return None


def load_set(root: Path | str, set_name: str) -> list[ObjectAsset]:
    """All objects of a built set, in manifest order. CgxError if the set is not built."""
    set_dir = Path(root) / set_name
    manifest = read_manifest(set_dir)
    if manifest is None:
        raise CgxError(f"{set_dir}: asset set not built (run `cgx assets build --out {root} --only {set_name}`)")
    return [load_object(set_dir / o["path"]) for o in manifest["objects"]]


def list_sets(root: Path | str) -> list[dict]:
    """Manifests of every set under ``root`` (built or imported), sorted by name."""
    root = Path(root)
    out = []
    if root.is_dir():
        for d in sorted(root.iterdir()):
            if d.is_dir() and not d.name.startswith("."):
                m = read_manifest(d)
                if m is not None:
                    out.append(m)
    return out


# ---------------------------------------------------------------------------------------------
# Specs from the config
# ---------------------------------------------------------------------------------------------


def _set_cfg(cfg, set_name: str):
    return getattr(cfg.sets, set_name.replace("-", "_"))


def contacts_cfg(cfg, set_name: str):
    """The contact settings a set's candidates are built with: ``cfg.contacts`` (an AssetsConfig's),
    with the set's own ``contact_height_band`` in place of the shared band when it has one."""
    band = getattr(_set_cfg(cfg, set_name), "contact_height_band", None)
    return cfg.contacts if band is None else dataclasses.replace(cfg.contacts, height_band=tuple(band))


def without_none(d: dict) -> dict:
    """``d`` without the keys whose value is None: an optional setting left unset hashes as it did
    before the setting existed (so adding one does not rebuild every set or re-run every run)."""
    return {k: v for k, v in d.items() if v is not None}


def set_specs(cfg, set_name: str) -> list:
    """The ObjectSpecs of a generated set (cheap: parameters and primitives only)."""
    from cgx.assets import procedural

    s = _set_cfg(cfg, set_name)
    if set_name == "boxes":
        return [procedural.box_spec(set_name, f"box_{i:03d}", procedural.sample_box(s, i), s.friction)
                for i in range(s.count)]
    if set_name == "chairs-procedural":
        return [procedural.chair_spec(set_name, f"chair_{i:03d}", procedural.sample_chair(s, i), s.friction)
                for i in range(s.count)]
    if set_name == "chairs-ikea-style":
        from cgx.assets import ikea

        return ikea.ikea_specs(set_name, s)
    if set_name == "dishwasher":
        from cgx.assets import articulated

        return articulated.dishwasher_specs(set_name, s)
    raise CgxError(f"unknown asset set {set_name!r} (known: {', '.join(SET_NAMES)})")


def config_hash(cfg, set_name: str) -> str:
    from cgx.assets.files import text_hash

    return text_hash({
        "set": set_name,
        "config": without_none(dataclasses.asdict(_set_cfg(cfg, set_name))),
        "contacts": dataclasses.asdict(contacts_cfg(cfg, set_name)),
        "version": GENERATOR_VERSION,
    })


# ---------------------------------------------------------------------------------------------
# Writing one object
# ---------------------------------------------------------------------------------------------


def contact_seed(base: int, set_name: str, name: str) -> list[int]:
    return [int(base), zlib.crc32(f"{set_name}/{name}".encode())]


def write_object(spec, folder: Path, ccfg, check: bool = True) -> dict:
    """Write one object's folder; returns its manifest entry. Raises ValueError with a reason when
    the object is unusable (MuJoCo rejects it, too few candidates)."""
    from cgx.assets import contacts, mjcf
    from cgx.assets.files import files_hash, write_json, write_npz, write_obj
    from cgx.assets.geometry import canonical_mesh, union_mesh
    from cgx.assets.preview import write_preview

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    # visual meshes: the whole object at rest (mesh.obj) and, for articulated objects, one per body
    if spec.visual is not None:
        import trimesh

        whole = canonical_mesh(trimesh.Trimesh(*spec.visual, process=False))
    else:
        whole = union_mesh(spec.world_parts())
        if not whole.is_watertight:  # a generator bug (touching parts), not user input
            raise ValueError("the visual mesh (union of the parts) is not watertight")
    write_obj(folder / "mesh.obj", whole.vertices, whole.faces)
    visual_files = {"object": "mesh.obj"}
    if len(spec.bodies) > 1:
        visual_files = {}
        for b in spec.bodies:
            if b.parts:
                m = union_mesh(b.parts)
                write_obj(folder / f"visual_{b.name}.obj", m.vertices, m.faces)
                visual_files[b.name] = f"visual_{b.name}.obj"
    for fname, part in mjcf.part_files(spec).items():
        import trimesh

        hull = canonical_mesh(trimesh.convex.convex_hull(part.vertices))
        write_obj(folder / fname, hull.vertices, hull.faces)
    (folder / "object.xml").write_text(mjcf.object_xml(spec, visual_files))
    if check:
        check_mujoco(folder / "object.xml")

    seed = contact_seed(ccfg.seed, spec.set, spec.name)
    if spec.kind == "box" or ccfg.source == "uniform":
        cand = contacts.uniform_candidates(spec, whole, ccfg, seed)
    else:
        cand = contacts.object_candidates(spec, whole, ccfg, seed, spec.contact_bodies)
    write_npz(folder / "contacts.npz", points=cand.points.astype(np.float64),
              normals=cand.normals.astype(np.float64), bodies=cand.bodies.astype("<U16"))

    meta = {
        "set": spec.set,
        "name": spec.name,
        "kind": spec.kind,
        "family": spec.family,
        "params": _jsonable(spec.params),
        "mass": float(spec.mass),
        "friction": float(spec.friction),
        "bbox": np.round(np.asarray(whole.bounds), 7).tolist(),
        "contacts": {"count": int(len(cand.points)), "bodies": sorted(set(cand.bodies.tolist()))},
        "generator_version": GENERATOR_VERSION,
    }
    names = sorted(p.name for p in folder.iterdir() if p.name not in HASHED_FILES_EXCLUDE)
    write_json(folder / "meta.json", meta)  # hashed without its own hash field
    meta["hash"] = files_hash(folder, names + ["meta.json"])
    write_json(folder / "meta.json", meta)

    world_pts = cand.points + np.stack([spec.body_world_pos(b) for b in cand.bodies])
    write_preview(folder / "preview.png", whole.vertices, whole.faces, world_pts, cand.normals,
                  f"{spec.set}/{spec.name}  mass {spec.mass:.2f} kg")
    return {"name": spec.name, "hash": meta["hash"], "path": spec.name}


def object_hash(folder: Path) -> str | None:
    """Recompute an object folder's content hash; None if missing, broken or not matching meta."""
    folder = Path(folder)
    try:
        meta = json.loads((folder / "meta.json").read_text())
        stored = meta.pop("hash")
        meta_text = (json.dumps(meta, indent=2, sort_keys=True) + "\n").encode()
        names = sorted(p.name for p in folder.iterdir() if p.name not in HASHED_FILES_EXCLUDE)
        h = hashlib.sha256()  # same layout as cgx.assets.files.files_hash
        for name in sorted(names + ["meta.json"]):
            data = meta_text if name == "meta.json" else (folder / name).read_bytes()
            h.update(name.encode() + b"\0" + data + b"\0")
    except (OSError, ValueError, KeyError):
        return None
    return stored if h.hexdigest() == stored else None


def check_mujoco(xml_path: Path) -> None:
    import mujoco

    try:
        mujoco.MjModel.from_xml_path(str(xml_path))
    except Exception as err:  # mujoco raises ValueError with a multi-line message
        first = str(err).strip().splitlines()[0] if str(err).strip() else err.__class__.__name__
        raise ValueError(f"MuJoCo rejects the model: {first}") from None


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


def _build_one(spec, folder: str, ccfg) -> tuple[str, str, dict | str]:
    """Worker entry point: (set, name, manifest entry) or (set, name, error message)."""
    try:
        return spec.set, spec.name, write_object(spec, Path(folder), ccfg)
    except ValueError as err:
        return spec.set, spec.name, str(err)


# ---------------------------------------------------------------------------------------------
# Building sets
# ---------------------------------------------------------------------------------------------


def is_up_to_date(cfg, out: Path, set_name: str) -> bool:
    set_dir = Path(out) / set_name
    m = read_manifest(set_dir)
    if m is None or m.get("config_hash") != config_hash(cfg, set_name):
        return False
    expected = {s.name for s in set_specs(cfg, set_name)}
    if {o["name"] for o in m["objects"]} != expected:
        return False
    return all(object_hash(set_dir / o["path"]) == o["hash"] for o in m["objects"])


def swap_into_place(tmp: Path, final: Path) -> None:
    """Replace ``final`` by ``tmp`` with two renames (the old set survives until the new is in)."""
    old = final.parent / f".{final.name}.old-{os.getpid()}"
    if final.exists():
        final.rename(old)
    tmp.rename(final)
    if old.exists():
        shutil.rmtree(old)


def write_manifest(set_dir: Path, set_name: str, entries: list[dict], cfg_hash: str | None,
                   extra: dict | None = None) -> None:
    from cgx.assets.files import write_json

    data = {
        "set": set_name,
        "config_hash": cfg_hash,
        "generator_version": GENERATOR_VERSION,
        "objects": sorted(entries, key=lambda e: e["name"]),
        "built_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    data.update(extra or {})
    write_json(set_dir / "manifest.json", data)


def build_sets(cfg, out: Path, only: list[str] | None = None, jobs: int = 1, force: bool = False,
               progress: bool = True, on_status: Callable[[str, str], None] | None = None) -> dict:
    """Build the generated sets into ``out``; returns {set: "built" | "up to date"}.

    ``cfg`` is a :class:`cgx.config.AssetsConfig`. Sets whose manifest matches the config are left
    alone unless ``force``. Objects are written by ``jobs`` worker processes; each set appears in
    ``out`` only when all its objects are written.
    """
    out = Path(out)
    names = list(only) if only else list(SET_NAMES)
    for n in names:
        if n not in SET_NAMES:
            raise CgxError(f"--only: unknown asset set {n!r} (known: {', '.join(SET_NAMES)})")
    result: dict[str, str] = {}
    todo: dict[str, list] = {}
    for n in names:
        if not force and is_up_to_date(cfg, out, n):
            result[n] = "up to date"
        else:
            todo[n] = set_specs(cfg, n)
    for n in names:
        if n in result and on_status:
            on_status(n, "up to date")
    if not todo:
        return result

    out.mkdir(parents=True, exist_ok=True)
    tmps = {n: out / f".{n}.tmp-{os.getpid()}" for n in todo}
    for t in tmps.values():
        if t.exists():
            shutil.rmtree(t)
        t.mkdir()
    tasks = [(spec, str(tmps[n] / spec.name), contacts_cfg(cfg, n)) for n, specs in todo.items() for spec in specs]
    entries: dict[str, list[dict]] = {n: [] for n in todo}
    errors: list[str] = []
    try:
        for set_name, name, res in _run_tasks(tasks, jobs, progress):
            if isinstance(res, str):
                errors.append(f"{set_name}/{name}: {res}")
            else:
                entries[set_name].append(res)
        if errors:
            raise CgxError(errors[0] + (f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""))
        for n in todo:
            write_manifest(tmps[n], n, entries[n], config_hash(cfg, n))
            swap_into_place(tmps[n], out / n)
            result[n] = "built"
            if on_status:
                on_status(n, "built")
    finally:
        for t in tmps.values():
            if t.exists():
                shutil.rmtree(t, ignore_errors=True)
    return {n: result[n] for n in names}


def _run_tasks(tasks, jobs: int, progress: bool):
    """Yield each task's result as it finishes. Workers are forked before the progress bar's
    refresh thread starts (forking a process that has threads running is asking for deadlocks)."""
    with contextlib.ExitStack() as stack:
        if jobs > 1:
            pool = stack.enter_context(ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("fork")))
            futs = [pool.submit(_build_one, spec, folder, ccfg) for spec, folder, ccfg in tasks]
            results = (f.result() for f in as_completed(futs))
        else:
            results = (_build_one(spec, folder, ccfg) for spec, folder, ccfg in tasks)
        bar = None
        if progress:
            bar = Progress(TextColumn("[bold]building assets"), BarColumn(), MofNCompleteColumn(),
                           TimeElapsedColumn(), TextColumn("{task.description}"))
            stack.callback(bar.stop)
            bar.start()
            tid = bar.add_task("", total=len(tasks))
        for res in results:
            if bar:
                bar.update(tid, advance=1, description=f"{res[0]}/{res[1]}")
            yield res


def ensure_built(cfg, out: Path, sets: list[str]) -> None:
    """Build the named sets if they are missing or stale (quietly); no-op when up to date."""
    build_sets(cfg, out, only=sets, jobs=1, force=False, progress=False)
