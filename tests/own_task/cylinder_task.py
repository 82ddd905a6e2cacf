"""``cylinder_push``: a task of your own, outside cgx, registered by ``tasks.cylinder_push.factory``.

A point hand pushes a cylinder up a tilted round table to a goal. The cylinder rolls downhill
(+x) at ``roll_speed`` unless the hand holds or pushes it, and an episode ends early when it rolls
off the table's edge. The task declares its own outcomes (``outcomes``), judged in this order:

- ``fell_off``: the cylinder left the table (the episode ends on that step, and the task group
  pays -1 for it);
- ``success``: it ends the episode within ``success_radius`` of the goal;
- ``missed_contact``: the hand never touched it;
- ``too_slow``: touched, but not at the goal when the time ran out.

Two of them (``fell_off``, ``too_slow``) are not cgx's, and cgx's ``tipover`` and ``collision``
cannot happen here, so the task does not declare them: the store accepts exactly these four and
the reports draw them.

Torch only (no MuJoCo): the contract of ``cgx.sim.tasks`` (reward groups, ``extras``) on a 2-D
problem, every env in one tensor, randomness from one seeded ``torch.Generator``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDict

GROUPS = ("task", "exploration", "regularisation")
OUTCOMES = ("success", "too_slow", "missed_contact", "fell_off")
SUCCESS, TOO_SLOW, MISSED_CONTACT, FELL_OFF = range(len(OUTCOMES))


@dataclass
class CylinderParams:
    dt: float = 0.1
    episode_length_s: float = 4.0
    max_speed: float = 1.0
    roll_speed: float = 0.25  # m/s downhill while nothing holds it
    table_radius: float = 1.0
    cylinder_radius: float = 0.1
    hand_radius: float = 0.05
    start_radius: float = 0.7  # the cylinder starts anywhere within this distance of the centre
    hand_distance: tuple[float, float] = (0.3, 0.5)
    goal_distance: tuple[float, float] = (0.3, 0.6)  # uphill of the start, within 45 degrees
    success_radius: float = 0.15


class CylinderPushEnv:
    """The env (rsl_rl ``VecEnv`` by duck typing) with cgx's contract and this task's outcome set."""

    group_names = GROUPS
    outcomes = OUTCOMES

    def __init__(self, num_envs: int, seed: int, device: str, params: CylinderParams) -> None:
        self.p, self.num_envs, self.num_actions = params, int(num_envs), 2
        self.device = torch.device(device)
        self.max_episode_length = int(round(params.episode_length_s / params.dt))
        self.cfg = {"task": "cylinder_push", "dt": params.dt, "episode_length_s": params.episode_length_s}
        self.generator = torch.Generator(device=self.device).manual_seed(int(seed))
        n = self.num_envs
        z = lambda *shape: torch.zeros(n, *shape, device=self.device)  # noqa: E731
        self.hand, self.cyl, self.cyl_start, self.goal, self.cyl_vel, self.last_action = (z(2) for _ in range(6))
        self.touched = torch.zeros(n, dtype=torch.bool, device=self.device)
        self.completion_time = torch.full((n,), math.nan, device=self.device)
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=self.device)
        self.weights = torch.tensor([0.75, 0.10, 0.15], device=self.device)
        self._reset(torch.arange(n, device=self.device))

    def set_group_weights(self, weights: torch.Tensor) -> None:
        self.weights = torch.as_tensor(weights, dtype=torch.float, device=self.device).reshape(-1).clone()

    def get_observations(self) -> TensorDict:
        policy = torch.cat([self.cyl - self.hand, self.goal - self.cyl, self.cyl, self.last_action], dim=-1)
        critic = torch.cat([policy, self.cyl_vel], dim=-1)
        return TensorDict({"policy": policy, "critic": critic}, batch_size=[self.num_envs], device=self.device)

    def step(self, actions: torch.Tensor):
        p = self.p
        act = actions.to(self.device, torch.float).clamp(-1.0, 1.0)
        self.hand = self.hand + act * p.max_speed * p.dt
        rolled = self.cyl + torch.tensor([p.roll_speed * p.dt, 0.0], device=self.device)
        rel = rolled - self.hand
        dist = rel.norm(dim=-1, keepdim=True).clamp_min(1e-6)
        overlap = (p.cylinder_radius + p.hand_radius - dist).clamp_min(0.0)
        self.touched |= overlap.squeeze(-1) > 0
        new = rolled + rel / dist * overlap  # pushed out of the hand along the contact normal
        self.cyl_vel, self.cyl = (new - self.cyl) / p.dt, new

        to_goal = self.goal - self.cyl
        goal_dist = to_goal.norm(dim=-1)
        fell = self.cyl.norm(dim=-1) > p.table_radius
        r_task = (10.0 * (self.cyl_vel * to_goal / goal_dist.clamp_min(1e-6).unsqueeze(-1)).sum(-1)
                  + 15.0 * torch.exp(-goal_dist.square() / 0.25)) * p.dt - fell.float()
        r_exp = 3.0 * torch.exp(-(self.cyl - self.hand).norm(dim=-1) / 0.5) * p.dt
        r_reg = -0.5 * (act - self.last_action).square().sum(-1) * p.dt
        groups = torch.stack([r_task, r_exp, r_reg], dim=-1)
        self.last_action = act

        self.episode_length_buf += 1
        reached = (goal_dist < p.success_radius) & torch.isnan(self.completion_time)
        self.completion_time = torch.where(reached, self.episode_length_buf.float() * p.dt, self.completion_time)
        time_outs = (self.episode_length_buf >= self.max_episode_length) & ~fell
        dones = time_outs | fell
        ended = dones.nonzero(as_tuple=False).squeeze(-1)
        episodes = self._records(ended, fell)
        log = {"success_rate": episodes["success"].float().mean().item()} if ended.numel() else {}
        if ended.numel():
            self._reset(ended)
        extras: dict[str, Any] = {"reward_groups": groups, "time_outs": time_outs, "log": log, "episodes": episodes}
        return self.get_observations(), (groups * self.weights).sum(-1), dones.long(), extras

    def close(self) -> None:
        """Nothing to release."""

    def _uniform(self, n: int, lo: float, hi: float) -> torch.Tensor:
        return lo + (hi - lo) * torch.rand(n, generator=self.generator, device=self.device)

    def _reset(self, ids: torch.Tensor) -> None:
        p, n = self.p, ids.numel()
        r, a = p.start_radius * self._uniform(n, 0.0, 1.0).sqrt(), self._uniform(n, 0.0, 2 * math.pi)
        start = torch.stack([r * torch.cos(a), r * torch.sin(a)], dim=-1)
        b, d = self._uniform(n, 0.0, 2 * math.pi), self._uniform(n, *p.hand_distance)
        g, e = self._uniform(n, -math.pi / 4, math.pi / 4), self._uniform(n, *p.goal_distance)
        goal = start + torch.stack([-e * torch.cos(g), e * torch.sin(g)], dim=-1)
        self.cyl[ids], self.cyl_start[ids] = start, start
        self.hand[ids] = start + torch.stack([d * torch.cos(b), d * torch.sin(b)], dim=-1)
        self.goal[ids] = goal * (0.9 * p.table_radius / goal.norm(dim=-1, keepdim=True)).clamp(max=1.0)
        self.cyl_vel[ids], self.last_action[ids] = 0.0, 0.0
        self.touched[ids], self.episode_length_buf[ids], self.completion_time[ids] = False, 0, math.nan

    def _records(self, ids: torch.Tensor, fell: torch.Tensor) -> dict[str, torch.Tensor]:
        final = (self.goal[ids] - self.cyl[ids]).norm(dim=-1)
        success = (final < self.p.success_radius) & ~fell[ids]
        outcome = torch.full_like(ids, TOO_SLOW)
        outcome = torch.where(~self.touched[ids], MISSED_CONTACT, outcome)
        outcome = torch.where(success, SUCCESS, outcome)
        outcome = torch.where(fell[ids], FELL_OFF, outcome)
        return {"env_ids": ids.clone(), "outcome": outcome, "success": success,
                "completion_time": torch.where(success, self.completion_time[ids], math.nan),
                "final_distance": final, "displacement": (self.cyl[ids] - self.cyl_start[ids]).norm(dim=-1),
                "max_tilt": torch.zeros(ids.numel(), device=self.device),
                "touched": self.touched[ids].float()}  # a task extra: the store keeps it in extras_json


def make_env(config: Any = None, num_envs: int = 16, seed: int = 0, device: str = "cpu", **options: Any):
    """The factory cgx calls (``tasks.cylinder_push.factory: cylinder_task:make_env``).

    ``config``: cgx's config; its ``tasks.cylinder_push.episode_length_s`` sets the episode length.
    ``options``: what cgx passes besides (``episode_length_s`` from a profile wins; ``assets_root``,
    ``objects`` and ``sim_threads`` mean nothing here)."""
    params = CylinderParams()
    task = (getattr(config, "tasks", None) or {}).get("cylinder_push")
    if task is not None:
        params.episode_length_s = float(task.episode_length_s)
    if options.get("episode_length_s") is not None:
        params.episode_length_s = float(options["episode_length_s"])
    return CylinderPushEnv(num_envs, seed, device, params)
