"""The ``cgx`` command line. Thin: each area registers its commands; this file only composes them."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Optional

import typer

from cgx import __version__

app = typer.Typer(
    name="cgx",
    help=(
        "Contact-guided exploration with Multi-Critic PPO for non-prehensile locomanipulation.\n\n"
        "The whole experiment: `cgx assets build` (objects + contact candidates), "
        "`cgx run --method mc+ws --seeds 5` (train + evaluate into results.sqlite), "
        "`cgx report fig5` (the paper's figures from the store). `cgx demo` does a small version "
        "of all three in minutes."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich",
)

# Areas that contribute commands; each module has register(app). Missing areas are skipped so a
# partial checkout still gives a working CLI.
AREAS = ["cgx.assets.cli", "cgx.sim.cli", "cgx.rl.cli", "cgx.experiments.cli", "cgx.report.cli", "cgx.play.cli"]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"cgx {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    ctx: typer.Context,
    config: Optional[Path] = typer.Option(
        None, "--config", "-c", help="experiments.yaml to use (default: ./experiments.yaml, else cgx's own)."
    ),
    set_: list[str] = typer.Option(
        [], "--set", help="Override a config key, e.g. --set profiles.cpu.updates=300 (repeatable)."
    ),
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version."),
) -> None:
    ctx.obj = {"config": config, "set": set_}


@app.command("config")
def config_show(ctx: typer.Context, as_json: bool = typer.Option(False, "--json", help="Print as JSON."),
                task: Optional[str] = typer.Option(
                    None, "--task", metavar="NAME",
                    help="Print this task's resolved terms instead: every reward term (function, weight, "
                         "group, params; weight 0 is off), termination, event, outcome rule and sim setting, "
                         "after experiments.yaml's and --set's changes. Change one by its path, e.g. "
                         "--set tasks.box_push.rewards.object_velocity_to_goal.params.max_speed=0.3.")) -> None:
    """Validate experiments.yaml (with any --set overrides) and print the resolved config."""
    from cgx.console import get_config, print_json, user_errors

    cfg = user_errors(get_config)(ctx)
    if task is not None:
        from cgx.sim.tasks.spec import SPECS, spec_of

        spec = user_errors(spec_of)(task, cfg.tasks.get(task))
        if spec is None:
            user_errors(_no_spec)(task, list(SPECS))
        data = spec.describe()
        header = f"# {cfg.source}: task {task}, resolved"
    else:
        data, header = cfg.to_dict(), f"# {cfg.source}: valid"
    if as_json:
        print_json(data)
    else:
        import yaml

        typer.echo(header)
        typer.echo(yaml.safe_dump(data, sort_keys=False, default_flow_style=None).rstrip())


def _no_spec(task: str, known: list[str]) -> None:
    from cgx.errors import CgxError

    raise CgxError(f"--task {task}: no declared terms (cgx's tasks with a spec: {', '.join(known)}; "
                   f"a task of your own has one with tasks.{task}.spec)")


for _module in AREAS:
    try:
        _mod = importlib.import_module(_module)
    except ModuleNotFoundError as _err:
        if _err.name != _module:
            raise
        continue
    _mod.register(app)


def main() -> None:
    app()
