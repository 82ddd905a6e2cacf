"""Task registry: a task name -> the function that builds its vectorised env.

Every env built here is an rsl_rl ``VecEnv`` with cgx's extra contract (see ``docs`` in
``cgx/sim/vec_env.py``):

- ``env.group_names``: ``("task", "exploration", "regularisation")``
- ``env.set_group_weights(w)``: the weights used for the scalar (logging) reward
- ``env.outcomes``: the names of the outcomes its episodes end in (a tuple; absent means
  ``cgx.contracts.OUTCOMES``, which cgx's own tasks declare)
- ``extras["reward_groups"]``: (N, 3) per-group rewards of this step
- ``extras["time_outs"]``: (N,) bool, truncation (bootstrap) flags
- ``extras["log"]``: dict of scalar episode statistics
- ``extras["episodes"]``: dict of 1-D tensors, one entry per episode that ended this step:
  ``env_ids``, ``outcome`` (int index into ``env.outcomes``), ``success``, ``completion_time``,
  ``final_distance``, ``displacement``, ``max_tilt``, and task extras
  (e.g. ``joint_limit_fraction`` for the dishwasher)

Factories are given as "module:function" strings so that importing the registry is cheap and a
torch-only task needs no MuJoCo. A task of your own is registered the same way, by a
``tasks.<name>.factory`` path in experiments.yaml or a ``cgx.tasks`` entry point
(:mod:`cgx.sim.tasks.factories`); a factory is called as
``factory(config=..., num_envs=..., seed=..., device=..., **options)``.
"""

from __future__ import annotations

import functools
from typing import Any, Callable

from cgx.contracts import GROUP_NAMES, OUTCOMES
from cgx.errors import CgxError
from cgx.sim.tasks import factories

# the env contract's names, with the registry
__all__ = ["GROUP_NAMES", "OUTCOMES", "TASKS", "check_factory", "known_tasks", "make_env", "resolve_factory"]

TASKS: dict[str, str] = {
    "box_push": "cgx.sim.tasks.box_push:make_env",
    "chair_transport": "cgx.sim.tasks.chair_transport:make_env",
    "dishwasher_open": "cgx.sim.tasks.dishwasher_open:make_env",
    # A torch-only point-push task with the same contract: fast tests of the learner and the
    # experiment manager without MuJoCo (sim/tasks/toy_push.py).
    "toy_push": "cgx.sim.tasks.toy_push:make_env",
}


DECLARED = "cgx.sim.tasks._common:make_declared_env"  # the factory of a task declared by tasks.<name>.spec


def known_tasks(config: Any = None) -> list[str]:
    """cgx's tasks, the ``cgx.tasks`` entry points' and those ``config`` names a factory or a spec for."""
    return list(dict.fromkeys([*factories.known_tasks(config, TASKS), *_declared(config)]))


def _declared(config: Any) -> list[str]:
    return [name for name, t in (getattr(config, "tasks", None) or {}).items() if getattr(t, "spec", None)]


def resolve_factory(task: str, config: Any = None) -> tuple[Callable[..., Any], str]:
    """(the imported factory of ``task``, where its path is written); a CgxError line for an
    unknown task or a path that does not import."""
    if task in _declared(config):
        return functools.partial(factories.load_factory(DECLARED, "cgx.sim.tasks.DECLARED"), task=task), \
            f"tasks.{task}.spec"
    source = factories.factory_source(task, config, TASKS)
    if source is None:
        raise CgxError(f"unknown task {task!r} (known: {', '.join(known_tasks(config))}; a task of your own "
                       f"needs tasks.{task}.factory: 'module:function' in experiments.yaml)")
    path, where = source
    return factories.load_factory(path, where), where


def check_factory(task: str, config: Any = None) -> None:
    """Import ``task``'s factory where it is not one of cgx's own (a config path, an entry point),
    so that a path that does not import fails when a run is planned, not in the worker that builds
    the env; cgx's own are imported with the env (MuJoCo is slow to import)."""
    if task in _declared(config):
        return  # its spec function is imported when the run is planned (cgx.sim.tasks.spec.spec_of)
    source = factories.factory_source(task, config, TASKS)
    if source is None or source[0] != TASKS.get(task):
        resolve_factory(task, config)


def make_env(task: str, config: Any, num_envs: int, seed: int, device: str = "cpu", **kwargs: Any):
    """Build the env for ``task`` from a :class:`cgx.config.Config`."""
    factory, _ = resolve_factory(task, config)
    return factory(config=config, num_envs=num_envs, seed=seed, device=device, **kwargs)
