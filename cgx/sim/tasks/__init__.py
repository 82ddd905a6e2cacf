"""Task registry: a task name -> the function that builds its vectorised env.

Every env built here is an rsl_rl ``VecEnv`` with cgx's extra contract (see ``docs`` in
``cgx/sim/vec_env.py``):

- ``env.group_names``: ``("task", "exploration", "regularisation")``
- ``env.set_group_weights(w)``: the weights used for the scalar (logging) reward
- ``extras["reward_groups"]``: (N, 3) per-group rewards of this step
- ``extras["time_outs"]``: (N,) bool, truncation (bootstrap) flags
- ``extras["log"]``: dict of scalar episode statistics
- ``extras["episodes"]``: dict of 1-D tensors, one entry per episode that ended this step:
  ``env_ids``, ``outcome`` (int index into ``OUTCOMES``), ``success``, ``completion_time``,
  ``final_distance``, ``displacement``, ``max_tilt``, and task extras
  (e.g. ``joint_limit_fraction`` for the dishwasher)

Factories are given as "module:function" strings so that importing the registry is cheap and a
torch-only task needs no MuJoCo.
"""

from __future__ import annotations

import importlib
from typing import Any

from cgx.contracts import GROUP_NAMES, OUTCOMES
from cgx.errors import CgxError

__all__ = ["GROUP_NAMES", "OUTCOMES", "TASKS", "make_env"]  # the env contract's names, with the registry

TASKS: dict[str, str] = {
    "box_push": "cgx.sim.tasks.box_push:make_env",
    "chair_transport": "cgx.sim.tasks.chair_transport:make_env",
    "dishwasher_open": "cgx.sim.tasks.dishwasher_open:make_env",
    # A torch-only point-push task with the same contract: fast tests of the learner and the
    # experiment manager without MuJoCo (sim/tasks/toy_push.py).
    "toy_push": "cgx.sim.tasks.toy_push:make_env",
}


def make_env(task: str, config: Any, num_envs: int, seed: int, device: str = "cpu", **kwargs: Any):
    """Build the env for ``task`` from a :class:`cgx.config.Config`."""
    if task not in TASKS:
        raise CgxError(f"unknown task {task!r} (known: {', '.join(TASKS)})")
    module, fn = TASKS[task].split(":")
    return getattr(importlib.import_module(module), fn)(config=config, num_envs=num_envs, seed=seed, device=device, **kwargs)
