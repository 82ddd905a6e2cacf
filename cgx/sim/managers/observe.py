"""Observations: the policy and critic groups of cgx.sim.mdp.observations, fused, and the
policy's frame history.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from cgx.sim.kinematics import quat_axes_rows
from cgx.sim.mdp import observations

POLICY_OBS_DIM = 42  # one frame of the policy group (observations.POLICY); the critic group adds 11


def is_fused(policy: tuple, critic: tuple) -> bool:
    """Whether groups of these term functions are the ones :func:`compute_obs` fuses."""
    return policy == observations.POLICY and critic == observations.POLICY + observations.CRITIC_EXTRA


def compute_obs(env) -> TensorDict:
    """The policy and critic groups of the env's task spec.

    The task files' groups (``observations.POLICY``; the critic's adds ``CRITIC_EXTRA``) are fused:
    equal to concatenating the terms one by one (a test checks it), computed in numpy rows into one
    preallocated (53, N) buffer, the 8 world-frame vectors turned into the base frame together.
    Other groups (a term switched off) are the concatenation of their terms (:func:`compute_obs_terms`).
    """
    if not env._obs_fused:
        return compute_obs_terms(env)
    r, buf, w = env._rows, env._obs_buf, env._world
    c, s = env._yaw_cs_np
    base = r["base"]
    w[:, 0] = r["blv"]
    np.subtract(r["pos"], base, out=w[:, 1])
    quat_axes_rows(r["quat"], w[:, 2], w[:, 3], r["qq"])
    w[:, 4] = r["err"]
    w[:, 5] = r["vel"]
    w[:, 6] = r["ang"]
    np.subtract(r["target"], base, out=w[:, 7])
    bx = c * w[0] + s * w[1]  # (8, N): world -> base frame, x
    by = c * w[1] - s * w[0]
    buf[0:6] = r["q"] - env._arm_q_default_col
    buf[6:12] = r["dq"]
    buf[12:15] = env._gravity_col
    buf[15], buf[16], buf[17] = bx[0], by[0], w[2, 0]
    buf[18] = r["yaw_rate"]
    buf[19] = base[2]
    buf[20:30] = env._np["act"].T
    vec = buf[30:51].reshape(7, 3, -1)  # rows 30..50: 7 vectors x (x, y, z)
    vec[:, 0] = bx[1:]
    vec[:, 1] = by[1:]
    vec[:, 2] = w[2, 1:]
    buf[51] = env._np["obj_mass"]
    buf[52] = env._np["obj_friction"]
    out = torch.from_numpy(buf.T.astype(np.float32))
    return TensorDict({"policy": out[:, :POLICY_OBS_DIM], "critic": out}, batch_size=[env.num_envs])  # policy: a view


def observe(env, reset_ids: np.ndarray | None, advance: bool) -> TensorDict:
    """This step's observations, with the policy group as a stack of its last ``obs_history`` frames.

    ``advance``: a control step has passed, so every env's frames shift by one (the newest in
    front); ``reset_ids``: these envs start an episode, so all their frames are the new one (no
    frames from the episode before). With ``obs_history`` 1 this is :meth:`_compute_obs`.
    """
    obs = env._compute_obs()
    if env.obs_history == 1:
        return obs
    cur = obs["policy"]
    if env._history is None:  # the first reset: every frame is the current one
        hist = cur[:, None].repeat(1, env.obs_history, 1)
    elif advance:
        hist = torch.cat([cur[:, None], env._history[:, :-1]], dim=1)
    else:
        hist = env._history.clone()
    if reset_ids is not None:
        ids = torch.from_numpy(reset_ids)
        hist[ids] = cur[ids, None]
    env._history = hist
    return TensorDict({"policy": hist.reshape(env.num_envs, -1), "critic": obs["critic"]},
                      batch_size=[env.num_envs])


def final_obs(env, ids: np.ndarray) -> dict[str, torch.Tensor]:
    """The observations the envs ``ids`` end their episode on (before this step's reset), for
    learners that bootstrap a truncated episode from its last observation (gymnasium's same-step
    autoreset: ``CgxVectorEnv``'s ``infos["final_obs"]``). Off in training: rsl_rl bootstraps a
    time-out from the value of the step's own observation, so it needs none."""
    obs = env._compute_obs()
    pol = obs["policy"]
    if env.obs_history > 1 and env._history is not None:
        pol = torch.cat([pol[:, None], env._history[:, :-1]], dim=1).reshape(env.num_envs, -1)
    t = torch.from_numpy(ids)
    return {"env_ids": t, "policy": pol[t], "critic": obs["critic"][t]}


def compute_obs_terms(env, groups: dict[str, tuple] | None = None) -> TensorDict:
    """The observation groups term by term (default: the env's), each the float32 concatenation of
    its terms' values (tests compare the fused groups to it)."""
    groups = env.obs_groups if groups is None else groups
    out = {g: torch.cat([f(env) for f in funcs], dim=1).float() for g, funcs in groups.items()}
    return TensorDict(out, batch_size=[env.num_envs])
