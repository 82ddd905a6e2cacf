"""Reward terms: ``func(env, **params) -> (N,)`` arrays, Isaac Lab / mjlab style, each written once.

A term reads what the env derives once per step from the physics state: ``env.rows`` (each
quantity one row per component: ``vel``, ``err`` (goal - object), ``ee`` (the hook), ``target``
(the sampled contact point) as (3, N); ``tilt`` as (N,)), ``env.goal_distance()`` and
``env.ee_target_distance()`` (the two norms several terms share, computed once a step),
``env.buffers`` (``act``, ``prev``, ``raw``: (N, 10) clipped, last and raw actions; ``goal_dist0``
(N,)) and ``env.contact_row`` (N,) bool, through ``env.ops`` (cgx.sim.mdp.ops): numpy on the CPU,
torch on a device, so the same term runs on both. The env multiplies each term by its weight and
by the control step (0.02 s), as Isaac Lab's reward manager does; the weights live in the task files.

A term of one's own may instead return a torch tensor computed from the env's (N, 3) attributes
(``env.goal_err``, ``env.ee_pos``, ...): the reward manager takes either.
"""

from __future__ import annotations


def object_velocity_to_goal(env, max_speed: float = 1.0, min_speed: float | None = None):
    """Speed of the object (tracked point) along the direction to its goal, clipped to
    [min_speed, max_speed] (min_speed defaults to -max_speed).

    Clipping stops the term from rewarding flinging the object; negative values penalise pushing it
    away from the goal (``min_speed=0`` drops that penalty: a tuning option, see reports/tuning.md).
    """
    v, e = env.rows["vel"], env.rows["err"]
    dot = v[0] * e[0] + v[1] * e[1] + v[2] * e[2]  # = torch's (N, 3) sum(dim=1): sequential
    lo = -max_speed if min_speed is None else min_speed
    return env.ops.clip(dot / env.ops.clip(env.goal_distance(), 1e-6), lo, max_speed)


def object_position_tracking(env, std: float = 1.0, relative: bool = False):
    """1 - tanh(d / std) of the object-goal distance d: still sloped across the whole 2 m goal disk.

    ``relative``: tanh(d0 / std) - tanh(d / std) instead, d0 the distance at the episode's reset
    (``goal_dist0``). Same slope in d, shifted by a per-episode constant so that it is 0 until the
    object moves. Why: the absolute form pays ~0.1-0.3 per step whatever the robot does, an "alive
    bonus" that makes every terminating outcome (collision, tipover) cost the task critic the rest
    of the episode's reward, so the task head (weight 0.75) teaches the robot to keep away from the
    object before it has ever pushed it (measured: see reports/tuning.md).
    """
    t = env.ops.tanh(env.goal_distance() / std)
    if relative:
        return env.ops.tanh(env.buffers["goal_dist0"] / std) - t
    return 1.0 - t


def ee_contact_tracking(env, std: float = 0.5, sharp_std: float | None = None):
    """exp(-d / std) of the distance d from the hook (site ``ee``) to the sampled contact point.

    ``sharp_std``: the mean of exp(-d / std) and exp(-d / sharp_std) instead. Why: the actor does not
    observe which candidate was sampled (the paper gives it to the critic only), so the best it can
    do is the hook position that maximises the reward averaged over the object's candidates. With
    the broad kernel alone that position is near the candidates' centre: on a box it lies inside
    the box (the hook presses on a face), on a chair under the seat, between the legs, touching
    nothing. A sharp second kernel moves the optimum onto the candidates (reports/tuning.md, fifth
    pass) while the broad one keeps paying at arm's length.
    """
    d = env.ee_target_distance()
    broad = env.ops.exp(-d / std)
    if sharp_std is None:
        return broad
    return broad * 0.5 + env.ops.exp(-d / sharp_std) * 0.5


def action_rate(env, dims: slice | list[int]):
    """Squared change of the (clipped) actions in ``dims`` since the last step (positive; weight < 0)."""
    d = env.buffers["act"][:, dims] - env.buffers["prev"][:, dims]
    return env.ops.sum_cols(d * d)


def hook_height(env, min_height: float = 0.15):
    """exp(max(0, min_height - z_ee)) - 1: zero above min_height, growing as the hook nears the floor."""
    return env.ops.exp(env.ops.clip(min_height - env.rows["ee"][2], 0.0)) - 1.0


def action_limits(env):
    """How far the policy's raw actions leave [-1, 1] (sum of excesses; the env clips them)."""
    return env.ops.sum_cols(env.ops.clip(env.ops.abs(env.buffers["raw"]) - 1.0, 0.0))


def failure_termination(env):
    """1 where this step ends the episode as a failure (base-object collision where it terminates,
    or tipover where it terminates), else 0. Weight < 0: the termination penalty.

    Why (cgx's, not a paper term): with terminations and a regularisation group that is negative
    every step, ending the episode early is a *gain* for the regularisation critic (no more
    penalties), so without a price on failing, a policy learns to ram the object to end episodes
    (measured: see reports/tuning.md).
    """
    failed = env.contact_row & bool(env.terminate_on_contact)
    if env.kind == "free" and env.terminate_on_tipover:
        failed = failed | (env.rows["tilt"] > env.max_tilt_deg)
    return env.ops.as_float(failed)


def base_contact(env):
    """1 where the base touched the object in this control step, else 0 (weight < 0: the penalty of
    ``base_contact: penalise``, under which contact does not end the episode)."""
    return env.ops.as_float(env.contact_row)
