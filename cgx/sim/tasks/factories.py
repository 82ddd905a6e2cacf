"""Where a task's env factory comes from: cgx's own tasks, a ``cgx.tasks`` entry point, or a
``tasks.<name>.factory`` path in experiments.yaml.

A factory is named by a ``"module:attribute"`` string and imported only when an env is built, so
listing the tasks stays cheap. Precedence: the config's path (written for this experiment), then
cgx's own tasks (an installed package cannot take over ``box_push``), then the entry points.

This module reads the config it is handed (``config.tasks[name].factory``) and never imports
:mod:`cgx.config`: sim sits below the config layer.
"""

from __future__ import annotations

import importlib
from importlib import metadata
from typing import Any, Callable, Mapping

from cgx.errors import CgxError

ENTRY_POINT_GROUP = "cgx.tasks"


def entry_point_tasks() -> dict[str, str]:
    """{task: "module:attribute"} of the installed packages' ``cgx.tasks`` entry points."""
    return {ep.name: f"{ep.module}:{ep.attr}" if ep.attr else ep.module
            for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def configured_factories(config: Any) -> dict[str, str]:
    """{task: path} of the config's tasks that name a ``factory``."""
    tasks = getattr(config, "tasks", None) or {}
    return {name: t.factory for name, t in tasks.items() if getattr(t, "factory", None)}


def factory_source(task: str, config: Any, builtin: Mapping[str, str]) -> tuple[str, str] | None:
    """(path, where it is written) of ``task``'s factory, None for a task nobody registers.

    ``where`` is what an error names: ``tasks.<task>.factory``, ``entry point cgx.tasks:<task>``
    or ``cgx.sim.tasks.TASKS[<task>]``."""
    configured = configured_factories(config)
    if task in configured:
        source = getattr(config, "source", None)  # the experiments.yaml it came from
        return configured[task], f"{source + ': ' if source else ''}tasks.{task}.factory"
    if task in builtin:
        return builtin[task], f"cgx.sim.tasks.TASKS[{task!r}]"
    points = entry_point_tasks()
    if task in points:
        return points[task], f"entry point {ENTRY_POINT_GROUP}:{task}"
    return None


def known_tasks(config: Any, builtin: Mapping[str, str]) -> list[str]:
    """Every task an env can be built for: cgx's, the entry points', the config's factories."""
    return list(dict.fromkeys([*builtin, *entry_point_tasks(), *configured_factories(config)]))


def load_factory(path: str, where: str) -> Callable[..., Any]:
    """Import ``"module:attribute"``; a bad path is one CgxError line naming ``where`` and the path."""
    module, sep, attr = path.partition(":") if isinstance(path, str) else ("", "", "")
    if not (sep and all(p.isidentifier() for p in module.split(".") + attr.split("."))):
        raise CgxError(f"{where} = {path!r}: must be 'module:attribute', e.g. mypkg.tasks:make_env")
    try:
        obj: Any = importlib.import_module(module)
    except Exception as err:  # noqa: BLE001 - a user's module: any failure to import it is their path's
        reason = " ".join(str(err).split())  # one line, whatever the module raised
        raise CgxError(f"{where} = {path!r}: cannot import {module!r} ({type(err).__name__}: {reason})") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise CgxError(f"{where} = {path!r}: module {module!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise CgxError(f"{where} = {path!r}: {attr!r} is not callable (a factory make_env(config, num_envs, seed, "
                       "device, **options))")
    return obj
