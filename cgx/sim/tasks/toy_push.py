"""``toy_push``: a torch-only exploration problem with cgx's env contract (no MuJoCo).

Why it exists: to show that the learner's contact-guided exploration matters on a problem where
it must, and to let the experiment manager run end to end in seconds.

The problem, in 2-D: a point "hand" (radius 0.05 m) starts 1.6-2.4 m from a disk "block"
(radius 0.15 m) and must push the block into a 0.2 m radius around a goal 0.6-1.2 m from the
block. The hand moves at up to 1 m/s; the block moves only when pushed (kinematic push along the
contact normal). Rewards, in three groups (each term x weight x control dt, as Isaac Lab does):

- task: block velocity towards the goal (10.0) and block-goal position tracking (15.0,
  ``exp(-d^2 / 0.25)``). Both are blind to the hand until it touches the block: tracking is a
  constant per episode and the velocity term is zero. Random hand motion rarely reaches a block
  2 m away, so the task reward alone gives almost no signal: the exploration problem.
- exploration: hand tracking of a contact point sampled at reset from 8 candidates on the block's
  perimeter (3.0, ``exp(-d / 0.5)``: a kernel with a usable slope at 2 m, unlike a Gaussian).
  Only the critic observes the sampled point (privileged), as in the paper. The sampled point is
  usually not where the block must be pushed from, so the shaping left on pulls the hand to the
  wrong side: it finds the block, then spoils the task.
- regularisation: action rate (-0.5 * |a_t - a_{t-1}|^2) and action limits (-1.0 * excess over
  [-1, 1]).

Outcomes per episode (cgx.contracts.OUTCOMES): ``success`` if the block ends within 0.2 m of the
goal, ``missed_contact`` if it moved less than 0.2 m, otherwise ``timeout``. Episodes end only by
time-out (truncation, bootstrapped).

Everything is vectorised over envs; randomness comes from one seeded ``torch.Generator``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import torch
from tensordict import TensorDict

from cgx.contracts import GROUP_NAMES, INITIAL_WEIGHTS, OUTCOMES
from cgx.contracts import MISSED_CONTACT as OUTCOME_MISSED
from cgx.contracts import SUCCESS as OUTCOME_SUCCESS
from cgx.contracts import TIMEOUT as OUTCOME_TIMEOUT
from cgx.errors import CgxError


@dataclass
class ToyPushParams:
    """Sizes and reward weights of the toy (the defaults are the tested problem)."""

    dt: float = 0.1
    episode_length_s: float = 10.0
    max_speed: float = 1.0
    hand_radius: float = 0.05
    block_radius: float = 0.15
    hand_distance: tuple[float, float] = (1.6, 2.4)
    goal_distance: tuple[float, float] = (0.6, 1.2)
    success_radius: float = 0.2
    missed_contact_displacement: float = 0.2
    arena: float = 4.0
    contact_candidates: int = 8
    # reward term weights (x dt)
    w_block_velocity: float = 10.0
    w_position_tracking: float = 15.0
    position_tracking_std2: float = 0.25
    w_contact_tracking: float = 3.0
    contact_kernel_length: float = 0.5
    w_action_rate: float = -0.5
    w_action_limits: float = -1.0


class ToyPushEnv:
    """rsl_rl ``VecEnv`` (duck-typed) plus cgx's reward-group contract. See the module docstring."""

    group_names = GROUP_NAMES
    outcomes = OUTCOMES  # extras["episodes"]["outcome"] indexes these (success, missed_contact, timeout occur)

    def __init__(self, num_envs: int, seed: int = 0, device: str = "cpu", params: ToyPushParams | None = None) -> None:
        if num_envs < 1:
            raise CgxError(f"num_envs = {num_envs!r}: must be at least 1")
        self.p = params or ToyPushParams()
        self.num_envs = int(num_envs)
        self.num_actions = 2
        self.device = torch.device(device)
        self.max_episode_length = int(round(self.p.episode_length_s / self.p.dt))
        self.cfg = asdict(self.p)
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(int(seed))
        n, dev = self.num_envs, self.device
        z2 = lambda: torch.zeros(n, 2, device=dev)  # noqa: E731
        self.hand, self.hand_vel, self.block, self.block_start, self.goal = z2(), z2(), z2(), z2(), z2()
        self.block_vel, self.contact_offset, self.last_action = z2(), z2(), z2()
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=dev)
        self.completion_time = torch.full((n,), math.nan, device=dev)
        self.group_sums = torch.zeros(n, 3, device=dev)
        self.group_weights = torch.tensor([INITIAL_WEIGHTS[g] for g in GROUP_NAMES], device=dev)
        angles = torch.arange(self.p.contact_candidates, device=dev) * (2 * math.pi / self.p.contact_candidates)
        self.candidates = self.p.block_radius * torch.stack([torch.cos(angles), torch.sin(angles)], dim=-1)
        self._reset(torch.arange(n, device=dev))

    # -- contract -------------------------------------------------------------------------------

    def set_group_weights(self, weights: torch.Tensor) -> None:
        """Weights of the scalar reward returned by ``step`` (logging; the learner uses the groups)."""
        w = torch.as_tensor(weights, dtype=torch.float, device=self.device).reshape(-1)
        if w.numel() != 3:
            raise CgxError(f"set_group_weights: expected 3 weights {GROUP_NAMES}, got {w.numel()}")
        self.group_weights = w.clone()

    def get_observations(self) -> TensorDict:
        hand_to_block = self.block - self.hand
        block_to_goal = self.goal - self.block
        policy = torch.cat([hand_to_block, block_to_goal, self.hand_vel / self.p.max_speed, self.last_action], dim=-1)
        contact = self.block + self.contact_offset - self.hand
        critic = torch.cat([policy, contact, self.block_vel], dim=-1)
        return TensorDict({"policy": policy, "critic": critic}, batch_size=[self.num_envs], device=self.device)

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        p = self.p
        raw = actions.to(self.device, torch.float)
        act = raw.clamp(-1.0, 1.0)
        # Hand: velocity command, kept inside the arena.
        self.hand_vel = act * p.max_speed
        hand = (self.hand + self.hand_vel * p.dt).clamp(-p.arena, p.arena)
        # Block: pushed out of the hand along the contact normal.
        rel = self.block - hand
        dist = rel.norm(dim=-1, keepdim=True).clamp_min(1e-6)
        penetration = (p.block_radius + p.hand_radius - dist).clamp_min(0.0)
        new_block = self.block + rel / dist * penetration
        self.block_vel = (new_block - self.block) / p.dt
        self.block, self.hand = new_block, hand

        # Rewards by group.
        to_goal = self.goal - self.block
        goal_dist = to_goal.norm(dim=-1)
        goal_dir = to_goal / goal_dist.clamp_min(1e-6).unsqueeze(-1)
        r_task = (p.w_block_velocity * (self.block_vel * goal_dir).sum(-1)
                  + p.w_position_tracking * torch.exp(-goal_dist.square() / p.position_tracking_std2))
        contact_dist = (self.block + self.contact_offset - self.hand).norm(dim=-1)
        r_exp = p.w_contact_tracking * torch.exp(-contact_dist / p.contact_kernel_length)
        r_reg = (p.w_action_rate * (act - self.last_action).square().sum(-1)
                 + p.w_action_limits * (raw.abs() - 1.0).clamp_min(0.0).sum(-1))
        groups = torch.stack([r_task, r_exp, r_reg], dim=-1) * p.dt
        self.last_action = act
        self.group_sums += groups

        self.episode_length_buf += 1
        reached = (goal_dist < p.success_radius) & torch.isnan(self.completion_time)
        self.completion_time = torch.where(reached, self.episode_length_buf.float() * p.dt, self.completion_time)
        time_outs = self.episode_length_buf >= self.max_episode_length
        dones = time_outs.clone()

        extras: dict[str, Any] = {"reward_groups": groups, "time_outs": time_outs, "log": {}}
        ended = dones.nonzero(as_tuple=False).squeeze(-1)
        if ended.numel() > 0:
            extras["episodes"] = self._episode_records(ended)
            ep = extras["episodes"]
            extras["log"] = {
                "success_rate": ep["success"].float().mean().item(),
                "final_distance": ep["final_distance"].mean().item(),
                **{f"reward/{g}": self.group_sums[ended, i].mean().item() for i, g in enumerate(GROUP_NAMES)},
            }
            self._reset(ended)
        else:
            extras["episodes"] = self._empty_records()
        rewards = (groups * self.group_weights).sum(-1)
        return self.get_observations(), rewards, dones.long(), extras

    _STATE = ("hand", "hand_vel", "block", "block_start", "goal", "block_vel", "contact_offset", "last_action",
              "episode_length_buf", "completion_time", "group_sums", "group_weights")

    def state_dict(self) -> dict[str, Any]:
        """The episodes in progress and the sampling generator (a resumed run continues them)."""
        return {"num_envs": self.num_envs, "generator": self.generator.get_state(),
                **{k: getattr(self, k).clone() for k in self._STATE}}

    def load_state_dict(self, d: dict[str, Any]) -> None:
        if d.get("num_envs") != self.num_envs:
            raise ValueError(f"env state for num_envs = {d.get('num_envs')!r}, this env has {self.num_envs!r}")
        self.generator.set_state(d["generator"])
        for k in self._STATE:
            getattr(self, k).copy_(d[k])  # in place: rsl_rl's runner may hold episode_length_buf

    def close(self) -> None:
        """Nothing to release (torch tensors only); present for symmetry with the MuJoCo envs."""

    # -- internals ------------------------------------------------------------------------------

    def _uniform(self, n: int, lo: float, hi: float) -> torch.Tensor:
        return lo + (hi - lo) * torch.rand(n, generator=self.generator, device=self.device)

    def _polar(self, n: int, rng: tuple[float, float]) -> torch.Tensor:
        r = self._uniform(n, *rng)
        a = self._uniform(n, 0.0, 2 * math.pi)
        return torch.stack([r * torch.cos(a), r * torch.sin(a)], dim=-1)

    def _reset(self, ids: torch.Tensor) -> None:
        n = ids.numel()
        self.block[ids] = 0.0
        self.block_start[ids] = 0.0
        self.hand[ids] = self._polar(n, self.p.hand_distance)
        self.goal[ids] = self._polar(n, self.p.goal_distance)
        pick = torch.randint(self.p.contact_candidates, (n,), generator=self.generator, device=self.device)
        self.contact_offset[ids] = self.candidates[pick]
        self.hand_vel[ids] = 0.0
        self.block_vel[ids] = 0.0
        self.last_action[ids] = 0.0
        self.episode_length_buf[ids] = 0
        self.completion_time[ids] = math.nan
        self.group_sums[ids] = 0.0

    def _episode_records(self, ids: torch.Tensor) -> dict[str, torch.Tensor]:
        p = self.p
        final_distance = (self.goal[ids] - self.block[ids]).norm(dim=-1)
        displacement = (self.block[ids] - self.block_start[ids]).norm(dim=-1)
        success = final_distance < p.success_radius
        outcome = torch.full_like(ids, OUTCOME_TIMEOUT)
        outcome = torch.where(displacement < p.missed_contact_displacement, OUTCOME_MISSED, outcome)
        outcome = torch.where(success, OUTCOME_SUCCESS, outcome)
        return {
            "env_ids": ids.clone(),
            "outcome": outcome,
            "success": success,
            "completion_time": self.completion_time[ids].clone(),
            "final_distance": final_distance,
            "displacement": displacement,
            "max_tilt": torch.zeros(ids.numel(), device=self.device),
        }

    def _empty_records(self) -> dict[str, torch.Tensor]:
        e = torch.zeros(0, device=self.device)
        return {"env_ids": torch.zeros(0, dtype=torch.long, device=self.device),
                "outcome": torch.zeros(0, dtype=torch.long, device=self.device),
                "success": torch.zeros(0, dtype=torch.bool, device=self.device),
                "completion_time": e, "final_distance": e.clone(), "displacement": e.clone(), "max_tilt": e.clone()}


_IGNORED_KWARGS = ("assets_root", "objects", "sim_threads", "backend")


def make_env(config: Any = None, num_envs: int = 64, seed: int = 0, device: str = "cpu", **kwargs: Any) -> ToyPushEnv:
    """Registry entry for ``toy_push``.

    ``episode_length_s`` overrides the episode length (else ``config.tasks["toy_push"]`` if the
    config has that task, else 10 s). ``assets_root`` / ``objects`` / ``sim_threads`` are accepted
    and ignored (the toy has no assets and no physics threads); any other keyword must be a
    :class:`ToyPushParams` field.
    """
    params = ToyPushParams()
    tasks = getattr(config, "tasks", None) or {}
    if "toy_push" in tasks and tasks["toy_push"].episode_length_s is not None:
        params.episode_length_s = float(tasks["toy_push"].episode_length_s)
    episode_length_s = kwargs.pop("episode_length_s", None)
    if episode_length_s is not None:
        params.episode_length_s = float(episode_length_s)
    for k in _IGNORED_KWARGS:
        kwargs.pop(k, None)
    fields = set(asdict(params))
    for k, v in kwargs.items():
        if k not in fields:
            raise CgxError(f"toy_push: unknown option {k}={v!r} (known: {', '.join(sorted(fields | {'episode_length_s'}))})")
        setattr(params, k, v)
    if params.episode_length_s <= 0:
        raise CgxError(f"toy_push: episode_length_s = {params.episode_length_s!r}: must be positive")
    return ToyPushEnv(num_envs, seed=seed, device=device, params=params)
