"""Reward terms: pure functions ``func(env, **params) -> (N,)`` tensors, Isaac Lab / mjlab style.

Each reads the derived buffers the env fills once per step (``env.goal_err``, ``env.obj_vel``,
``env.ee_pos``, ``env.target_pos``, ``env.actions``, ...), so a term is a few tensor operations and
can be tested on hand-made values without MuJoCo. The env multiplies each term by its weight and by
the control step (0.02 s), as Isaac Lab's reward manager does; the weights live in the task files.
"""

from __future__ import annotations

import torch


def object_velocity_to_goal(env, max_speed: float = 1.0, min_speed: float | None = None) -> torch.Tensor:
    """Speed of the object (tracked point) along the direction to its goal, clipped to
    [min_speed, max_speed] (min_speed defaults to -max_speed).

    Clipping stops the term from rewarding flinging the object; negative values penalise pushing it
    away from the goal (``min_speed=0`` drops that penalty: a tuning option, see reports/tuning.md).
    """
    err = env.goal_err
    dist = err.norm(dim=1).clamp_min(1e-6)
    lo = -max_speed if min_speed is None else min_speed
    return ((env.obj_vel * err).sum(dim=1) / dist).clamp(lo, max_speed)


def object_position_tracking(env, std: float = 1.0, relative: bool = False) -> torch.Tensor:
    """1 - tanh(d / std) of the object-goal distance d: still sloped across the whole 2 m goal disk.

    ``relative``: tanh(d0 / std) - tanh(d / std) instead, d0 the distance at the episode's reset
    (``env.goal_dist0``). Same slope in d, shifted by a per-episode constant so that it is 0 until
    the object moves. Why: the absolute form pays ~0.1-0.3 per step whatever the robot does, an
    "alive bonus" that makes every terminating outcome (collision, tipover) cost the task critic
    the rest of the episode's reward, so the task head (weight 0.75) teaches the robot to keep
    away from the object before it has ever pushed it (measured: see reports/tuning.md).
    """
    d = env.goal_err.norm(dim=1)
    if relative:
        return torch.tanh(env.goal_dist0 / std) - torch.tanh(d / std)
    return 1.0 - torch.tanh(d / std)


def ee_contact_tracking(env, std: float = 0.5, sharp_std: float | None = None) -> torch.Tensor:
    """exp(-d / std) of the distance d from the hook (site ``ee``) to the sampled contact point.

    ``sharp_std``: the mean of exp(-d / std) and exp(-d / sharp_std) instead. Why: the actor does not
    observe which candidate was sampled (the paper gives it to the critic only), so the best it can
    do is the hook position that maximises the reward averaged over the object's candidates. With
    the broad kernel alone that position is near the candidates' centre: on a box it lies inside
    the box (the hook presses on a face), on a chair under the seat, between the legs, touching
    nothing. A sharp second kernel moves the optimum onto the candidates (reports/tuning.md, fifth
    pass) while the broad one keeps paying at arm's length.
    """
    if sharp_std is None:
        return torch.exp(-(env.ee_pos - env.target_pos).norm(dim=1) / std)
    d = (env.ee_pos - env.target_pos).norm(dim=1)
    return 0.5 * torch.exp(-d / std) + 0.5 * torch.exp(-d / sharp_std)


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


def failure_termination(env) -> torch.Tensor:
    """1 where this step ends the episode as a failure (base-object collision where it terminates,
    or tipover where it terminates), else 0. Weight < 0: the termination penalty.

    Why (cgx's, not a paper term): with terminations and a regularisation group that is negative
    every step, ending the episode early is a *gain* for the regularisation critic (no more
    penalties), so without a price on failing, a policy learns to ram the object to end episodes
    (measured: see reports/tuning.md).
    """
    failed = env.contact.clone() if env.terminate_on_contact else torch.zeros_like(env.contact)
    if env.kind == "free" and env.terminate_on_tipover:
        failed |= env.obj_tilt > env.max_tilt_deg
    return failed.to(torch.float64)


def base_contact(env) -> torch.Tensor:
    """1 where the base touched the object in this control step, else 0 (weight < 0: the penalty of
    ``base_contact: penalise``, under which contact does not end the episode)."""
    return env.contact.to(torch.float64)
