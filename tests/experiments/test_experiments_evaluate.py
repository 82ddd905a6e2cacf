"""Episode collection: exactly N episodes, a fixed quota per env (no bias to short episodes), order."""

from __future__ import annotations

import torch

from cgx.experiments.evaluate import collect_episodes, split_quota
from cgx.contracts import OUTCOMES


class EndsEveryKSteps:
    """Env i ends an episode every i + 1 steps; outcome and success record (env, episode number)."""

    def __init__(self, n: int):
        self.num_envs, self.max_episode_length = n, n + 1
        self.t = torch.zeros(n, dtype=torch.long)
        self.count = torch.zeros(n, dtype=torch.long)
        self.length = torch.arange(n) + 1

    def get_observations(self):
        return torch.zeros(self.num_envs, 1)

    def step(self, actions):
        self.t += 1
        done = self.t >= self.length
        ids = done.nonzero().flatten()
        eps = {"env_ids": ids, "outcome": (ids % len(OUTCOMES)), "success": ids == 0,
               "final_distance": ids.float() * 100 + self.count[ids].float(), "completion_time": torch.full((len(ids),), float("nan"))}
        self.count[ids] += 1
        self.t[ids] = 0
        return self.get_observations(), torch.zeros(self.num_envs), done, {"episodes": eps}


def policy(obs, stochastic_output=False):
    return torch.zeros(obs.shape[0], 1)


def test_quota_splits_episodes_evenly():
    q, off = split_quota(10, 4)
    assert q.tolist() == [3, 3, 2, 2] and off.tolist() == [0, 3, 6, 8]


def test_exactly_n_episodes_with_a_fixed_quota_per_env():
    rows = collect_episodes(EndsEveryKSteps(4), policy, 10)
    assert [r["episode"] for r in rows] == list(range(10))
    # env e contributes its first quota[e] episodes, in order: final_distance = 100 e + k
    assert [r["final_distance"] for r in rows] == [0, 1, 2, 100, 101, 102, 200, 201, 300, 301]
    assert {r["outcome"] for r in rows} <= set(OUTCOMES)
    assert [r["success"] for r in rows[:3]] == [True] * 3 and not any(r["success"] for r in rows[3:])


def test_collection_is_repeatable():
    a, b = collect_episodes(EndsEveryKSteps(3), policy, 7), collect_episodes(EndsEveryKSteps(3), policy, 7)
    assert len(a) == 7 and repr(a) == repr(b)  # repr: NaN completion times compare equal
