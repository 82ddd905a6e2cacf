"""A random-policy rollout of an env with throughput against bare ``mujoco.rollout`` (``cgx env check``).

The ratio compares, in the same process on the same models and buffers, a full env step (actions ->
controls, physics, kinematics, observations, rewards, terminations, outcomes, resets) with the bare
physics call (``Rollout.rollout`` for every structure group + copying the last substep's state back).
The two are timed in alternating blocks so that load from other processes hits both alike.

Two bare baselines: ``raw`` steps the physics on from where the env stands with the last controls
held (the issue's definition, kept for comparison across sessions); ``raw_replay`` replays the
env's own pre-step states and controls of the block, one call a control step, so the bare physics
does exactly the work the env's physics did (it measured 4-8 % faster than ``raw``: a held
command lets the arm settle on fewer contacts than random actions do). ``ratio_replay`` is
therefore the stricter overhead measure.

With ``reference`` (an env of the same task, seed and size on another backend, ``cgx env check
--backend warp`` builds one on ``rollout``), every step's actions drive both, and the largest
absolute difference of their physics states over the rollout is ``max_state_error_vs_rollout``.

An env without MuJoCo physics (``toy_push``, a torch-only task of your own) gets the rollout, its
outcome counts (in the names it declares) and its own throughput; the raw baselines and their
ratios are None.
"""

from __future__ import annotations

import time
from typing import Any

import torch

from cgx.sim.tasks.env_outcomes import declared_outcomes, outcome_names


def random_rollout(env: Any, steps: int, seed: int = 0, block: int = 10, progress: Any = None,
                   task: str | None = None, reference: Any = None) -> dict:
    """Step ``env`` with uniform random actions in [-1, 1]; returns dims, reward-group means,
    outcome counts and throughput (``env_steps_per_s``, ``raw_steps_per_s``, ``ratio``), and with
    ``reference`` the largest state difference from it (``max_state_error_vs_rollout``)."""
    g = torch.Generator().manual_seed(seed)
    n = env.num_envs
    obs = env.get_observations()
    group_sum = torch.zeros(len(env.group_names), dtype=torch.float64)
    outcomes = declared_outcomes(env, task)
    counts = {o: 0 for o in outcomes}
    physics = hasattr(env, "raw_rollout_seconds")  # a MuJoCo env: the bare-physics baselines apply
    env_time = raw_time = replay_time = 0.0
    state_error = 0.0
    done_steps = 0
    while done_steps < steps:
        k = min(block, steps - done_steps)
        acts = [torch.rand(n, env.num_actions, generator=g) * 2 - 1 for _ in range(k)]
        inputs = []  # (state before, controls of) each step, recorded outside the timed step
        for a in acts:
            state0 = env.state.copy() if physics else None
            t = time.perf_counter()
            _, _, _, ex = env.step(a)
            env_time += time.perf_counter() - t
            if reference is not None:
                reference.step(a)
                state_error = max(state_error, float(abs(env.state - reference.state).max()))
            if physics:
                inputs.append((state0, env.ctrl.copy()))
            group_sum += ex["reward_groups"].double().mean(0).cpu()
            for o in outcome_names(ex["episodes"]["outcome"].tolist(), outcomes, task):
                counts[o] += 1
        if physics:
            raw_time += env.raw_rollout_seconds(k)
            replay_time += env.raw_replay_seconds(inputs)
        done_steps += k
        if progress is not None:
            progress(k)
    env_sps = steps * n / env_time
    raw_sps = steps * n / raw_time if physics else None
    replay_sps = steps * n / replay_time if physics else None
    return {
        "task": task or getattr(env, "cfg", {}).get("task"),
        "backend": env.physics.name if physics else None,
        "num_envs": n,
        "steps": steps,
        "sim_threads": getattr(env, "nthread", 1),
        "num_actions": env.num_actions,
        "obs_dims": {k: int(v.shape[1]) for k, v in obs.items()},
        "objects": len(env.objects) if hasattr(env, "objects") else None,
        "structure_groups": len(env.physics.groups) if physics else None,
        "max_episode_length": int(env.max_episode_length),
        "reward_group_means": dict(zip(env.group_names, (group_sum / steps).tolist())),
        "outcomes": counts,
        "physics_resets": int(env.physics_resets_total) if physics else None,
        "env_steps_per_s": env_sps,
        "raw_steps_per_s": raw_sps,
        "ratio": env_sps / raw_sps if physics else None,
        "raw_replay_steps_per_s": replay_sps,
        "ratio_replay": env_sps / replay_sps if physics else None,
        "max_state_error_vs_rollout": state_error if reference is not None else None,
        # warp: how many structure groups replay their step as a CUDA graph, and whether a world
        # dropped contacts or constraint rows in the check (then raise nconmax / njmax)
        "cuda_graphs": getattr(env.physics, "cuda_graphs", None) if physics else None,
        "overflowed": env.physics.overflowed() if hasattr(getattr(env, "physics", None), "overflowed") else None,
    }
