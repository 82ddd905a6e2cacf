"""Observations: the task's observation groups, each its terms (cgx.sim.mdp.observations) in
order, written into one (rows, N) buffer once a step, and the policy's frame history.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDict

POLICY_OBS_DIM = 42  # one frame of the default policy group (observations.POLICY); the critic group adds 11


@dataclass
class Layout:
    """Where each distinct term of the groups writes in the buffer, and each group's rows (a slice
    where they are contiguous: the default policy group is the first 42 of the critic's 53, a view)."""

    terms: list  # (func, slice)
    groups: dict  # group -> slice or index tensor of rows
    rows: int


def layout(env) -> Layout:
    """The layout of ``env.obs_groups``, from one evaluation of each term on the env's rows."""
    at, terms, where = 0, [], {}
    for funcs in env.obs_groups.values():
        for f in funcs:
            if f not in where:
                d = len(_rows_of(f(env)))
                where[f] = slice(at, at + d)
                terms.append((f, where[f]))
                at += d
    groups = {}
    for g, funcs in env.obs_groups.items():
        idx = np.concatenate([np.arange(where[f].start, where[f].stop) for f in funcs])
        contiguous = bool((np.diff(idx) == 1).all())
        groups[g] = slice(int(idx[0]), int(idx[-1]) + 1) if contiguous else torch.from_numpy(idx)
    return Layout(terms, groups, at)


def _rows_of(v) -> list:
    """A term's value as a list of rows: a list of rows, a (d, N) or (d, 1) array, or a torch
    (N, d) tensor (a term written against the env's torch attributes)."""
    if isinstance(v, torch.Tensor):
        return list(v.detach().cpu().numpy().T)
    if isinstance(v, np.ndarray):
        return list(v) if v.ndim == 2 else [v]
    return list(v)


def compute_obs(env) -> TensorDict:
    """The observation groups of the env's task spec: each term's rows written into the env's
    (rows, N) buffer, then one float32 copy (N, rows) that every group is a view (or a gather) of."""
    lay = env._obs_layout
    if lay is None:
        lay = env._obs_layout = layout(env)
        env._obs_buf = np.zeros((lay.rows, env.num_envs))
    buf = env._obs_buf
    for f, sl in lay.terms:
        v = f(env)
        if isinstance(v, np.ndarray) and v.ndim == 2:
            buf[sl] = v
        else:
            for i, row in enumerate(_rows_of(v)):
                buf[sl.start + i] = row
    out = torch.from_numpy(buf.T.astype(np.float32))
    return TensorDict({g: out[:, idx] for g, idx in lay.groups.items()}, batch_size=[env.num_envs])


def observe(env, reset_ids: np.ndarray | None, advance: bool) -> TensorDict:
    """This step's observations, with the policy group as a stack of its last ``obs_history`` frames.

    ``advance``: a control step has passed, so every env's frames shift by one (the newest in
    front); ``reset_ids``: these envs start an episode, so all their frames are the new one (no
    frames from the episode before). With ``obs_history`` 1 this is :func:`compute_obs`.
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
