"""Shared CLI plumbing: the rich console, config loading from the global options, one-line errors.

Each area of cgx (assets, sim, rl, experiments, report) defines its commands in its own ``cli.py``
with a ``register(app)`` function; ``cgx.cli`` composes them. Heavy imports (torch, mujoco) happen
inside the command functions so that ``cgx --help`` stays fast.
"""

from __future__ import annotations

import functools
import sys
from typing import Any, Callable

import typer
from rich.console import Console
from rich.markup import escape

from cgx.config import Config, ConfigError, from_raw, resolve_raw
from cgx.errors import CgxError

console = Console(stderr=False)
err_console = Console(stderr=True)


def fail(message: str, code: int = 2) -> None:
    """Print one line to stderr and exit."""
    # escape: a message's "[min, max]" or "[task, exploration]" is text, not rich markup
    err_console.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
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


def raw_config(ctx: typer.Context, overrides: list[str] | None = None) -> tuple[dict, str]:
    """The raw config tree named by the global ``--config`` (default: ./experiments.yaml, else cgx's
    own) with the global ``--set`` overrides and ``overrides`` applied; and its source name."""
    obj = ctx.find_root().obj or {}
    return resolve_raw(obj.get("config"), list(obj.get("set", []) or []) + list(overrides or []))


def get_config(ctx: typer.Context, overrides: list[str] | None = None) -> Config:
    """The validated config of :func:`raw_config`."""
    return from_raw(*raw_config(ctx, overrides))


def print_json(data: Any) -> None:
    import json

    sys.stdout.write(json.dumps(data, indent=2, default=str) + "\n")
