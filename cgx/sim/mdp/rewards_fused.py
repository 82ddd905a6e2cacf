"""The env's fast path for the reward terms of :mod:`cgx.sim.mdp.rewards`: same values, fewer ops.

Why: every control step evaluates ~7-8 terms. Each term function is a handful of torch ops on
(N, 3) tensors the env must first copy out of its numpy state rows; at N = 256 a torch op costs
~1-3 us, a numpy op ~0.4 us, and the reward terms were ~0.25 ms of the ~1.4 ms the env added to
~6 ms of physics per step. The kernels here read the env's numpy rows (``env._rows``, the action
buffers), share what several terms need (the object-goal and hook-target distances, computed once
per step by the env) and keep torch only where numpy would round differently: vector norms,
``tanh``, ``exp`` and sums over more than three elements run as the very torch op the term function
runs, on a tensor of the same values and layout, so every kernel is bit-identical to its term.

Contract (tests/sim/test_sim_terms_fused.py checks it on live envs of all three tasks, for every
term and every params dict the tasks and the tuning options use): for a term whose function is in
:data:`KERNELS` with params the kernel accepts, :func:`reward_terms` returns exactly
``func(env, **params)``. Any other term -- a new function, a params key or value type a kernel does
not know -- goes through that generic call, so adding a term never needs this module.
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Real
from typing import Any, Callable

import numpy as np
import torch

from cgx.sim.mdp import rewards


def _num(x: Any) -> bool:
    return isinstance(x, Real) and not isinstance(x, bool)


def _dims(x: Any) -> bool:
    if isinstance(x, slice):
        return all(v is None or isinstance(v, int) for v in (x.start, x.stop, x.step))
    return isinstance(x, (list, tuple)) and len(x) > 0 and all(isinstance(v, int) and not isinstance(v, bool) for v in x)


@dataclass(frozen=True)
class Kernel:
    """A fused term: ``fn(env, **params)`` (same defaults as the term function) and, per params key,
    a check of the value types it handles (anything else takes the generic path)."""

    fn: Callable[..., Any]
    params: dict[str, Callable[[Any], bool]]
    required: tuple[str, ...] = ()

    def accepts(self, params: dict) -> bool:
        for k, v in params.items():
            check = self.params.get(k)
            if check is None or not check(v):
                return False
        return all(k in params for k in self.required)


def _velocity_to_goal(env, max_speed: float = 1.0, min_speed: float | None = None) -> np.ndarray:
    r = env._rows
    v, e = r["vel"], r["err"]
    dot = v[0] * e[0] + v[1] * e[1] + v[2] * e[2]  # = torch's (N, 3) sum(dim=1): sequential (tested)
    lo = -max_speed if min_speed is None else min_speed
    return np.minimum(np.maximum(dot / np.maximum(env._goal_distance(), 1e-6), lo), max_speed)


def _position_tracking(env, std: float = 1.0, relative: bool = False) -> np.ndarray:
    th = torch.tanh(torch.from_numpy(env._goal_distance() / std)).numpy()
    if relative:
        return torch.tanh(env.goal_dist0 / std).numpy() - th
    return 1.0 - th


def _ee_contact_tracking(env, std: float = 0.5) -> np.ndarray:
    return torch.exp(torch.from_numpy(-env._ee_target_distance() / std)).numpy()


def _action_rate(env, dims: slice | list[int]) -> np.ndarray:
    nb = env._np
    d = nb["act"][:, dims] - nb["prev"][:, dims]
    return torch.from_numpy(d * d).sum(dim=1).numpy()  # torch's sum over the same contiguous (N, k) values


def _hook_height(env, min_height: float = 0.15) -> np.ndarray:
    return torch.exp(torch.from_numpy(np.maximum(min_height - env._rows["ee"][2], 0.0))).numpy() - 1.0


def _action_limits(env) -> np.ndarray:
    return torch.from_numpy(np.maximum(np.abs(env._np["raw"]) - 1.0, 0.0)).sum(dim=1).numpy()


def _failure_termination(env) -> np.ndarray:
    failed = env._contact_np.copy()
    if env.kind == "free" and env.spec.terminate_on_tipover:
        failed |= env._rows["tilt"] > env.spec.max_tilt_deg
    return failed.astype(np.float64)


KERNELS: dict[Callable, Kernel] = {
    rewards.object_velocity_to_goal: Kernel(_velocity_to_goal, {"max_speed": _num, "min_speed": lambda x: x is None or _num(x)}),
    rewards.object_position_tracking: Kernel(_position_tracking, {"std": _num, "relative": lambda x: isinstance(x, bool)}),
    rewards.ee_contact_tracking: Kernel(_ee_contact_tracking, {"std": _num}),
    rewards.action_rate: Kernel(_action_rate, {"dims": _dims}, required=("dims",)),
    rewards.hook_height: Kernel(_hook_height, {"min_height": _num}),
    rewards.action_limits: Kernel(_action_limits, {}),
    rewards.failure_termination: Kernel(_failure_termination, {}),
}


def kernel_for(term: Any) -> Kernel | None:
    """The fused kernel that evaluates ``term`` (a RewardTerm), or None: the generic path."""
    k = KERNELS.get(term.func)
    return k if k is not None and k.accepts(term.params) else None


class RewardEvaluator:
    """Evaluates a list of reward terms, each by its kernel or generically.

    Which path a term takes is decided again whenever a term's function or a params value changes
    (tuning code edits ``params`` on a live env, cgx.rl.tune): on every call the terms are compared
    with the ones of the last decision, by identity (a value replaced by an equal one re-plans,
    harmlessly; values are never compared with ``==``, which a tensor would answer elementwise).
    """

    def __init__(self) -> None:
        self._seen: list[tuple[Callable, tuple]] = []
        self._plan: list[Kernel | None] = []

    def _unchanged(self, terms: list) -> bool:
        if len(terms) != len(self._seen):
            return False
        for t, (func, items) in zip(terms, self._seen):
            if t.func is not func or len(t.params) != len(items):
                return False
            for (k, v), (k0, v0) in zip(t.params.items(), items):
                if k is not k0 and k != k0 or v is not v0:
                    return False
        return True

    def rows(self, env, terms: list) -> np.ndarray:
        """(T, N) float64: row i = ``terms[i].func(env, **terms[i].params)`` (fused where known)."""
        if not self._unchanged(terms):
            self._seen = [(t.func, tuple(t.params.items())) for t in terms]
            self._plan = [kernel_for(t) for t in terms]
        out = np.empty((len(terms), env.num_envs))
        for i, (k, t) in enumerate(zip(self._plan, terms)):
            if k is not None:
                out[i] = k.fn(env, **t.params)  # numpy (N,)
            else:
                v = t.func(env, **t.params)
                out[i] = v.detach().cpu().numpy() if isinstance(v, torch.Tensor) else v
        return out


def reward_terms(env, terms: list) -> torch.Tensor:
    """(N, T) float64, column i = ``terms[i].func(env, **terms[i].params)`` (fused where known).

    ``env`` is a :class:`cgx.sim.vec_env.CgxVecEnv` whose derived rows are up to date (tests use
    this; the env keeps its own :class:`RewardEvaluator`)."""
    return torch.from_numpy(RewardEvaluator().rows(env, terms).T)
