"""Rewards: the task's reward terms evaluated into one (T, N) float64 buffer each step.

Each term is its function (cgx.sim.mdp.rewards, or one of a task's own) called on the env; one
that returns a torch tensor (a term written against the env's torch attributes) is copied in.
"""

from __future__ import annotations

import numpy as np
import torch


class RewardEvaluator:
    """``rows(env, terms)``: row i = ``terms[i].func(env, **terms[i].params)``, in a buffer reused
    from step to step (the next call overwrites it)."""

    def __init__(self) -> None:
        self._out = np.empty((0, 0))

    def rows(self, env, terms: list) -> np.ndarray:
        if self._out.shape != (len(terms), env.num_envs):
            self._out = np.empty((len(terms), env.num_envs))
        out = self._out
        for i, t in enumerate(terms):
            v = t.func(env, **t.params)
            out[i] = v.detach().cpu().numpy() if isinstance(v, torch.Tensor) else v
        return out


def reward_terms(env, terms: list) -> torch.Tensor:
    """(N, T) float64, column i = ``terms[i].func(env, **terms[i].params)`` (tests and tools; the env
    keeps its own :class:`RewardEvaluator`)."""
    return torch.from_numpy(RewardEvaluator().rows(env, terms).T.copy())
