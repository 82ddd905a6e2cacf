"""``cgx assets``: build, import, list and show asset sets."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from cgx.console import console, get_config, print_json, user_errors

assets_app = typer.Typer(help="Objects and their contact candidates: build, import, list, show.",
                         no_args_is_help=True)


def register(app: typer.Typer) -> None:
    app.add_typer(assets_app, name="assets")


def _out(ctx: typer.Context, out: Optional[Path]) -> tuple:
    cfg = get_config(ctx)
    return cfg, Path(out) if out is not None else Path(cfg.assets.out)


@assets_app.command("build")
@user_errors
def build(
    ctx: typer.Context,
    out: Optional[Path] = typer.Option(None, "--out", help="Assets folder (default: assets.out, 'assets')."),
    only: list[str] = typer.Option([], "--only", help="Build only this set (repeatable)."),
    jobs: int = typer.Option(1, "--jobs", "-j", min=1, help="Worker processes."),
    force: bool = typer.Option(False, "--force", help="Rebuild even when up to date."),
    as_json: bool = typer.Option(False, "--json", help="Print the per-set result as JSON."),
) -> None:
    """Build the asset sets of experiments.yaml (boxes, chairs, IKEA-style chairs, dishwasher)."""
    import time

    from cgx.assets.library import build_sets

    cfg, out = _out(ctx, out)
    t0 = time.perf_counter()
    result = build_sets(cfg.assets, out, only=list(only) or None, jobs=jobs, force=force,
                        progress=not as_json)
    dt = time.perf_counter() - t0
    if as_json:
        print_json({"out": str(out), "sets": result, "seconds": round(dt, 2)})
        return
    for name, status in result.items():
        console.print(f"{name}: {status}")
    if all(v == "up to date" for v in result.values()):
        console.print(f"nothing to do: {out} is up to date (use --force to rebuild)")
    else:
        console.print(f"built into {out} in {dt:.1f} s")


@assets_app.command("import")
@user_errors
def import_(
    ctx: typer.Context,
    paths: list[Path] = typer.Argument(..., help="Mesh files (OBJ, STL, GLB, PLY) or folders of parts; one object each."),
    set_name: str = typer.Option(..., "--set", help="The set to add the objects to (created if missing)."),
    out: Optional[Path] = typer.Option(None, "--out", help="Assets folder (default: assets.out)."),
    name: Optional[str] = typer.Option(None, "--name", help="Object name (single PATH only; default: file/folder name)."),
    height: Optional[float] = typer.Option(None, "--height", help="Scale to this height (m) along the up axis."),
    scale: Optional[float] = typer.Option(None, "--scale", help="Scale by this factor (e.g. 0.001 for mm)."),
    up: str = typer.Option("z", "--up", help="The mesh's up axis: y or z."),
    mass: float = typer.Option(3.0, "--mass", help="Object mass (kg)."),
    kind: str = typer.Option("chair", "--kind", help="chair (candidate algorithm) or box (visible-face samples)."),
    friction: float = typer.Option(0.8, "--friction", help="Sliding friction coefficient."),
    threshold: float = typer.Option(0.05, "--threshold", help="CoACD concavity threshold (smaller: more pieces)."),
    as_json: bool = typer.Option(False, "--json", help="Print the imported objects as JSON."),
) -> None:
    """Import user meshes as objects: cleaned, scaled, convex-decomposed, with contact candidates."""
    from cgx.assets.meshes import ImportOptions, import_objects

    cfg, out = _out(ctx, out)
    opts = ImportOptions(height=height, scale=scale, up=up, mass=mass, kind=kind, friction=friction,
                         threshold=threshold)
    entries = import_objects(list(paths), set_name, out, cfg.assets.contacts, opts, name=name)
    if as_json:
        print_json({"set": set_name, "out": str(out), "objects": entries})
        return
    for e in entries:
        console.print(f"imported {set_name}/{e['name']} -> {out / set_name / e['path']}")


@assets_app.command("list")
@user_errors
def list_(
    ctx: typer.Context,
    out: Optional[Path] = typer.Option(None, "--out", help="Assets folder (default: assets.out)."),
    as_json: bool = typer.Option(False, "--json", help="Print as JSON."),
) -> None:
    """The asset sets in the folder: object counts, whether up to date, hashes, when built."""
    from cgx.assets.files import text_hash
    from cgx.assets.library import SET_NAMES, config_hash, list_sets

    cfg, out = _out(ctx, out)
    rows = []
    for m in list_sets(out):
        generated = m["set"] in SET_NAMES
        rows.append({
            "set": m["set"],
            "objects": len(m["objects"]),
            "kind": "generated" if generated else "imported",
            "up_to_date": (m.get("config_hash") == config_hash(cfg.assets, m["set"])) if generated else None,
            "hash": text_hash([o["hash"] for o in m["objects"]])[:12],
            "built_at": m.get("built_at"),
        })
    if as_json:
        print_json({"out": str(out), "sets": rows})
        return
    if not rows:
        console.print(f"no asset sets in {out} (run `cgx assets build`)")
        return
    from rich.table import Table

    t = Table(title=f"asset sets in {out}")
    for c in ("set", "objects", "kind", "up to date", "hash", "built at"):
        t.add_column(c)
    for r in rows:
        u = "-" if r["up_to_date"] is None else ("yes" if r["up_to_date"] else "stale (config changed)")
        t.add_row(r["set"], str(r["objects"]), r["kind"], u, r["hash"], str(r["built_at"]))
    console.print(t)


@assets_app.command("show")
@user_errors
def show(
    ctx: typer.Context,
    target: str = typer.Argument(..., help="SET/OBJECT, e.g. chairs-procedural/chair_000."),
    out: Optional[Path] = typer.Option(None, "--out", help="Assets folder (default: assets.out)."),
    as_json: bool = typer.Option(False, "--json", help="Print as JSON."),
) -> None:
    """One object: generator parameters, mass, candidate statistics, files and preview path."""
    from cgx.assets.checks import candidate_stats
    from cgx.assets.library import load_object, read_manifest
    from cgx.errors import CgxError

    cfg, out = _out(ctx, out)
    if target.count("/") != 1:
        raise CgxError(f"{target!r}: expected SET/OBJECT, e.g. chairs-procedural/chair_000")
    set_name, obj = target.split("/")
    if read_manifest(out / set_name) is None:
        raise CgxError(f"{out / set_name}: no such asset set (see `cgx assets list`)")
    folder = out / set_name / obj
    if not (folder / "meta.json").exists():
        raise CgxError(f"{folder}: no such object in set {set_name}")
    a = load_object(folder)
    from cgx.assets.library import SET_NAMES, contacts_cfg

    band = contacts_cfg(cfg.assets, set_name).height_band if set_name in SET_NAMES else cfg.assets.contacts.height_band
    stats = candidate_stats(a, band)
    info = {
        "set": a.set, "name": a.name, "kind": a.kind, "family": a.meta.get("family"),
        "mass": a.mass, "friction": a.meta.get("friction"), "bbox": a.meta["bbox"], "hash": a.meta["hash"],
        "params": a.meta["params"], "candidates": stats,
        "files": {"xml": str(a.xml_path), "mesh": str(a.mesh_path), "contacts": str(folder / "contacts.npz"),
                  "preview": str(folder / "preview.png")},
    }
    if as_json:
        print_json(info)
        return
    console.print(f"[bold]{a.set}/{a.name}[/]  kind {a.kind}, family {info['family']}, mass {a.mass:.3f} kg, "
                  f"friction {info['friction']}")
    lo, hi = a.meta["bbox"]
    console.print(f"size {hi[0] - lo[0]:.3f} x {hi[1] - lo[1]:.3f} x {hi[2] - lo[2]:.3f} m")
    for k, v in a.meta["params"].items():
        console.print(f"  {k}: {v:.4g}" if isinstance(v, float) else f"  {k}: {v}")
    s = stats
    console.print(f"candidates: {s['count']} on {s['bodies']}, heights {s['height_range'][0]:.3f}-{s['height_range'][1]:.3f} m, "
                  f"{s['spread']} more than 3 cm from the others (closest pair {s['min_separation'] * 100:.1f} cm), "
                  f"max distance to the surface {s['max_surface_dist'] * 1000:.3f} mm")
    console.print(f"preview: {info['files']['preview']}")
