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
