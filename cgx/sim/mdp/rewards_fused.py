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
    """A fused term: ``fn(env, slot, **params)`` writes ``func(env, **params)`` into ``slot.row`` (same
    params defaults as the term function); per params key, a check of the value types it handles
    (anything else takes the generic path)."""

    fn: Callable[..., Any]
    params: dict[str, Callable[[Any], bool]]
    required: tuple[str, ...] = ()

    def accepts(self, params: dict) -> bool:
        for k, v in params.items():
            check = self.params.get(k)
            if check is None or not check(v):
                return False
        return all(k in params for k in self.required)


class Slot:
    """Where a kernel writes its term: ``row`` (N,) numpy and ``row_t``, a torch view of it (torch ops
    write through ``out=``), plus persistent scratch arrays with torch views (``buf``): no tensor is
    created per step, the torch calls are the few the values need."""

    def __init__(self, row: np.ndarray):
        self.row, self.row_t = row, torch.from_numpy(row)
        self._bufs: dict[tuple, tuple[np.ndarray, torch.Tensor]] = {}

    def buf(self, *shape: int) -> tuple[np.ndarray, torch.Tensor]:
        b = self._bufs.get(shape)
        if b is None:
            a = np.empty(shape)
            b = self._bufs[shape] = (a, torch.from_numpy(a))
        return b


def _velocity_to_goal(env, slot: Slot, max_speed: float = 1.0, min_speed: float | None = None) -> None:
    r = env._rows
    v, e = r["vel"], r["err"]
    dot = v[0] * e[0] + v[1] * e[1] + v[2] * e[2]  # = torch's (N, 3) sum(dim=1): sequential (tested)
    lo = -max_speed if min_speed is None else min_speed
    np.minimum(np.maximum(dot / np.maximum(env._goal_distance(), 1e-6), lo), max_speed, out=slot.row)


def _position_tracking(env, slot: Slot, std: float = 1.0, relative: bool = False) -> None:
    x, xt = slot.buf(env.num_envs)
    np.divide(env._goal_distance(), std, out=x)
    torch.tanh(xt, out=slot.row_t)
    if relative:
        np.subtract(torch.tanh(env.goal_dist0 / std).numpy(), slot.row, out=slot.row)
    else:
        np.subtract(1.0, slot.row, out=slot.row)


def _ee_contact_tracking(env, slot: Slot, std: float = 0.5, sharp_std: float | None = None) -> None:
    x, xt = slot.buf(env.num_envs)
    d = env._ee_target_distance()
    np.divide(np.negative(d), std, out=x)
    torch.exp(xt, out=slot.row_t)
    if sharp_std is not None:  # 0.5 * exp(-d / std) + 0.5 * exp(-d / sharp_std), as the term's torch ops
        np.divide(np.negative(d), sharp_std, out=x)
        torch.exp(xt, out=xt)
        np.multiply(slot.row, 0.5, out=slot.row)
        np.multiply(x, 0.5, out=x)
        np.add(slot.row, x, out=slot.row)


def _action_rate(env, slot: Slot, dims: slice | list[int]) -> None:
    nb = env._np
    d = nb["act"][:, dims]
    x, xt = slot.buf(*d.shape)
    np.subtract(d, nb["prev"][:, dims], out=x)
    np.multiply(x, x, out=x)
    torch.sum(xt, dim=1, out=slot.row_t)  # torch's sum over the same contiguous (N, k) values


def _hook_height(env, slot: Slot, min_height: float = 0.15) -> None:
    x, xt = slot.buf(env.num_envs)
    np.subtract(min_height, env._rows["ee"][2], out=x)
    np.maximum(x, 0.0, out=x)
    torch.exp(xt, out=slot.row_t)
    slot.row -= 1.0


def _action_limits(env, slot: Slot) -> None:
    raw = env._np["raw"]
    x, xt = slot.buf(*raw.shape)
    np.abs(raw, out=x)
    x -= 1.0
    np.maximum(x, 0.0, out=x)
    torch.sum(xt, dim=1, out=slot.row_t)


def _failure_termination(env, slot: Slot) -> None:
    failed = env._contact_np.copy() if env.terminate_on_contact else np.zeros_like(env._contact_np)
    if env.kind == "free" and env.terminate_on_tipover:
        failed |= env._rows["tilt"] > env.max_tilt_deg
    slot.row[:] = failed


KERNELS: dict[Callable, Kernel] = {
    rewards.object_velocity_to_goal: Kernel(_velocity_to_goal, {"max_speed": _num, "min_speed": lambda x: x is None or _num(x)}),
    rewards.object_position_tracking: Kernel(_position_tracking, {"std": _num, "relative": lambda x: isinstance(x, bool)}),
    rewards.ee_contact_tracking: Kernel(_ee_contact_tracking, {"std": _num, "sharp_std": lambda x: x is None or _num(x)}),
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
    (tuning code may edit ``params`` on a live env): on every
    call the terms are compared with the ones of the last decision, by identity (a value replaced by an equal one re-plans,
    harmlessly; values are never compared with ``==``, which a tensor would answer elementwise).
    """

    def __init__(self) -> None:
        self._seen: list[tuple[Callable, tuple]] = []
        self._plan: list[Kernel | None] = []
        self._out = np.empty((0, 0))
        self._slots: list[Slot] = []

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
        """(T, N) float64: row i = ``terms[i].func(env, **terms[i].params)`` (fused where known).

        The array is this evaluator's buffer: the next call overwrites it."""
        if not self._unchanged(terms):
            self._seen = [(t.func, tuple(t.params.items())) for t in terms]
            self._plan = [kernel_for(t) for t in terms]
        if self._out.shape != (len(terms), env.num_envs):
            self._out = np.empty((len(terms), env.num_envs))
            self._slots = [Slot(row) for row in self._out]
        out = self._out
        for i, (k, t) in enumerate(zip(self._plan, terms)):
            if k is not None:
                k.fn(env, self._slots[i], **t.params)
            else:
                v = t.func(env, **t.params)
                out[i] = v.detach().cpu().numpy() if isinstance(v, torch.Tensor) else v
        return out


def reward_terms(env, terms: list) -> torch.Tensor:
    """(N, T) float64, column i = ``terms[i].func(env, **terms[i].params)`` (fused where known).

    ``env`` is a :class:`cgx.sim.vec_env.CgxVecEnv` whose derived rows are up to date (tests use
    this; the env keeps its own :class:`RewardEvaluator`)."""
    return torch.from_numpy(RewardEvaluator().rows(env, terms).T.copy())
