"""Reward terms: pure functions ``func(env, **params) -> (N,)`` tensors, Isaac Lab / mjlab style.

Each reads the derived buffers the env fills once per step (``env.goal_err``, ``env.obj_vel``,
``env.ee_pos``, ``env.target_pos``, ``env.actions``, ...), so a term is a few tensor operations and
can be tested on hand-made values without MuJoCo. The env multiplies each term by its weight and by
the control step (0.02 s), as Isaac Lab's reward manager does; the weights live in the task files.
"""

from __future__ import annotations

import torch


def object_velocity_to_goal(env, max_speed: float = 1.0) -> torch.Tensor:
    """Speed of the object (tracked point) along the direction to its goal, clipped to +-max_speed.

    Clipping stops the term from rewarding flinging the object; negative values penalise pushing it
    away from the goal.
    """
    err = env.goal_err
    dist = err.norm(dim=1).clamp_min(1e-6)
    return ((env.obj_vel * err).sum(dim=1) / dist).clamp(-max_speed, max_speed)


def object_position_tracking(env, std: float = 1.0) -> torch.Tensor:
    """1 - tanh(d / std) of the object-goal distance d: still sloped across the whole 2 m goal disk."""
    return 1.0 - torch.tanh(env.goal_err.norm(dim=1) / std)


def ee_contact_tracking(env, std: float = 0.5) -> torch.Tensor:
    """exp(-d / std) of the distance d from the hook (site ``ee``) to the sampled contact point."""
    return torch.exp(-(env.ee_pos - env.target_pos).norm(dim=1) / std)


def action_rate(env, dims: slice | list[int]) -> torch.Tensor:
    """Squared change of the (clipped) actions in ``dims`` since the last step (positive; weight < 0)."""
    d = env.actions[:, dims] - env.prev_actions[:, dims]
    return (d * d).sum(dim=1)


def hook_height(env, min_height: float = 0.15) -> torch.Tensor:
    """exp(max(0, min_height - z_ee)) - 1: zero above min_height, growing as the hook nears the floor."""
    return torch.exp((min_height - env.ee_pos[:, 2]).clamp_min(0.0)) - 1.0


def action_limits(env) -> torch.Tensor:
    """How far the policy's raw actions leave [-1, 1] (sum of excesses; the env clips them)."""
    return (env.raw_actions.abs() - 1.0).clamp_min(0.0).sum(dim=1)
