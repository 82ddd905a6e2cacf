"""Env checkpoints: everything that changes while the env runs, saved with each training
checkpoint so that a resumed run continues the same episodes.
"""

from __future__ import annotations

from typing import Any

from tensordict import TensorDict


# the per-env buffers an episode in progress lives in (numpy views of the torch buffers)
EPISODE_BUFFERS = ("raw", "act", "prev", "max_tilt", "first_entry", "collided", "tipped", "goal",
                   "target_idx", "target_local", "target_on_door", "obj_start", "goal_dist0",
                   "obj_mass", "obj_friction", "ep_sums", "limit_frac_sum")
# added after env checkpoints were saved: a checkpoint without them resumes with zeros (they feed
# only the episode records of the dishwasher, never the learner)
ADDED_BUFFERS = ("near_limit_steps", "door_max")


def state_dict(env) -> dict[str, Any]:
    """Everything that changes while the env runs, as copies: the physics state, the episode
    buffers and counters, the per-env randomised model values, the sampling generator, the
    current observations and group weights.

    Why: a training run that resumes from a checkpoint continues the same episodes, so it gives
    the same numbers as one that was never interrupted (``cgx.experiments.train`` saves this
    with every checkpoint). :meth:`load_state_dict` restores it on an env built with the same
    task, objects, number of envs and seed.
    """
    nb = env._np
    d: dict[str, Any] = {
        "num_envs": env.num_envs, "nstate": env.nstate, "task": env.spec.name,
        "state": env.state.copy(), "episode_length": env.episode_length_buf.numpy().copy(),
        "contact": env._contact_np.copy(), "buffers": {k: nb[k].copy() for k in EPISODE_BUFFERS + ADDED_BUFFERS},
        **env.physics.object_params(),
        "generator": env.gen.get_state(), "group_weights": env.group_weights.clone(),
        "physics_resets_total": env.physics_resets_total,
        "yaw_cs": tuple(x.copy() for x in env._yaw_cs_np),
        "obs": {k: v.clone() for k, v in env._obs.items()},
    }
    if env.kind == "door":
        d["door"] = {"lever": env._door_lever.copy(), "kxv": env._door_kxv.copy(), "kv": env._door_kv.copy()}
    return d


def load_state_dict(env, d: dict[str, Any]) -> None:
    """Restore :meth:`state_dict` in place (the buffers keep their identity: views stay valid)."""
    for key, mine in (("task", env.spec.name), ("num_envs", env.num_envs), ("nstate", env.nstate)):
        if d.get(key) != mine:
            raise ValueError(f"env state for {key} = {d.get(key)!r}, this env has {mine!r}")
    frames = d["obs"]["policy"].shape[1] // env.policy_obs_dim  # checked before anything is written
    if frames != env.obs_history:
        raise ValueError(f"env state for obs_history = {frames}, this env has {env.obs_history}")
    nb = env._np
    env.state[:] = d["state"]
    env.episode_length_buf.numpy()[:] = d["episode_length"]
    env._contact_np[:] = d["contact"]
    for k in EPISODE_BUFFERS:
        nb[k][:] = d["buffers"][k]
    for k in ADDED_BUFFERS:
        nb[k][:] = d["buffers"].get(k, 0.0)
    env.physics.load_object_params(d)
    env.gen.set_state(d["generator"])
    env.group_weights = d["group_weights"].clone()
    env.physics_resets_total = int(d["physics_resets_total"])
    if env.kind == "door":
        env._door_lever[:], env._door_kxv[:], env._door_kv[:] = d["door"]["lever"], d["door"]["kxv"], d["door"]["kv"]
    env._update_derived()
    # as the last step left them (a reset env's rows there came from the partial derived pass)
    env._yaw_cs_np = tuple(x.copy() for x in d["yaw_cs"])
    env._obs = TensorDict({k: v.clone() for k, v in d["obs"].items()}, batch_size=[env.num_envs])
    if env.obs_history > 1:
        env._history = env._obs["policy"].reshape(env.num_envs, env.obs_history, -1).clone()
