"""Shared CLI plumbing: the rich console, config loading from the global options, one-line errors.

Each area of cgx (assets, sim, rl, experiments, report) defines its commands in its own ``cli.py``
with a ``register(app)`` function; ``cgx.cli`` composes them. Heavy imports (torch, mujoco) happen
inside the command functions so that ``cgx --help`` stays fast.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Any, Callable

import typer
from rich.console import Console

from cgx.config import Config, ConfigError, load_config, default_config, DEFAULT_CONFIG
from cgx.errors import CgxError

console = Console(stderr=False)
err_console = Console(stderr=True)


def fail(message: str, code: int = 2) -> None:
    """Print one line to stderr and exit."""
    err_console.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def user_errors(fn: Callable) -> Callable:
    """Decorator: ConfigError / CgxError / FileNotFoundError -> one line on stderr, exit 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (ConfigError, CgxError) as err:
            fail(str(err))

    return wrapper


def get_config(ctx: typer.Context, overrides: list[str] | None = None) -> Config:
    """The config named by the global ``--config`` (default ./experiments.yaml), with overrides."""
    obj = ctx.find_root().obj or {}
    path = obj.get("config")
    overrides = list(obj.get("set", []) or []) + list(overrides or [])
    if path is None:
        path = Path(DEFAULT_CONFIG)
        if not path.exists():
            cfg = default_config()
            if overrides:
                from cgx.config import apply_overrides, from_raw, read_yaml

                return from_raw(apply_overrides(read_yaml(cfg.source), overrides), cfg.source)
            return cfg
    return load_config(path, overrides)


def print_json(data: Any) -> None:
    import json

    sys.stdout.write(json.dumps(data, indent=2, default=str) + "\n")
