"""toy_push: the env contract, and that it is an exploration problem whose shaping spoils the task."""

import math

import pytest
import torch

from cgx.config import default_config
from cgx.errors import CgxError
from cgx.sim.tasks.toy_push import make_env
from cgx.sim.tasks import OUTCOMES, make_env as registry_make_env


def _unit(x):
    return x / x.norm(dim=-1, keepdim=True).clamp_min(1e-6)


def pusher(env):
    """A scripted solution: walk around the block to its far side from the goal, then push."""
    b, g, h = env.block, env.goal, env.hand
    gd = _unit(g - b)
    rb = env.p.block_radius + env.p.hand_radius
    rel = h - b
    along = (rel * gd).sum(-1, keepdim=True)
    side = _unit(rel - along * gd + 1e-3 * torch.stack([-gd[:, 1], gd[:, 0]], -1))
    behind = b - gd * (rb + 0.02)
    detour = b + side * (rb + 0.15) - gd * rb
    target = torch.where(along > -0.7 * rb, detour, behind)
    to = target - h
    move = _unit(to) * (to.norm(dim=-1, keepdim=True) / 0.1).clamp(max=1)
    push = gd * ((g - b).norm(dim=-1, keepdim=True) / 0.3).clamp(max=1)
    return torch.where((behind - h).norm(dim=-1, keepdim=True) < 0.05, push, move)


def chaser(env):
    """The exploration reward's maximiser: always head for the sampled contact point."""
    return _unit(env.block + env.contact_offset - env.hand)


def _run(env, policy, steps):
    records, sums = [], torch.zeros(3)
    for _ in range(steps):
        _, _, _, extras = env.step(policy(env))
        sums += extras["reward_groups"].sum(0)
        if extras["episodes"]["env_ids"].numel():
            records.append(extras["episodes"])
    eps = {k: torch.cat([r[k] for r in records]) for k in records[0]}
    return eps, sums / env.num_envs


def test_contract_shapes_and_episode_records():
    env = make_env(None, 32, seed=0)
    assert env.group_names == ("task", "exploration", "regularisation")
    obs = env.get_observations()
    assert obs["policy"].shape == (32, 8) and obs["critic"].shape == (32, 12)
    assert env.num_actions == 2 and env.max_episode_length == 100
    for t in range(env.max_episode_length):
        obs, rew, dones, extras = env.step(torch.zeros(32, 2))
        assert rew.shape == (32,) and dones.shape == (32,)
        assert extras["reward_groups"].shape == (32, 3) and extras["time_outs"].dtype == torch.bool
        torch.testing.assert_close(rew, extras["reward_groups"] @ env.group_weights)
        if t < env.max_episode_length - 1:
            assert not dones.any() and extras["episodes"]["env_ids"].numel() == 0 and extras["log"] == {}
    ep = extras["episodes"]
    assert dones.all() and extras["time_outs"].all()
    assert set(ep) >= {"env_ids", "outcome", "success", "completion_time", "final_distance", "displacement", "max_tilt"}
    assert all(v.shape == (32,) for v in ep.values())
    # A hand that never moves never touches the block: missed contact, no completion time.
    assert (ep["outcome"] == OUTCOMES.index("missed_contact")).all()
    assert torch.isnan(ep["completion_time"]).all() and not ep["success"].any()
    assert set(extras["log"]) == {"success_rate", "final_distance", "reward/task", "reward/exploration",
                                  "reward/regularisation"}
    assert all(isinstance(v, float) for v in extras["log"].values())
    assert (env.episode_length_buf == 0).all()  # reset


def test_seeded_and_vectorised():
    a, b, c = make_env(None, 64, seed=5), make_env(None, 64, seed=5), make_env(None, 64, seed=6)
    g = torch.Generator().manual_seed(0)
    for _ in range(30):
        act = torch.randn(64, 2, generator=g)
        oa, ob, oc = a.step(act)[0], b.step(act)[0], c.step(act)[0]
    torch.testing.assert_close(oa["critic"], ob["critic"], rtol=0, atol=0)
    assert not torch.allclose(oa["critic"], oc["critic"])


def test_random_episode_lengths_from_the_runner_are_respected():
    env = make_env(None, 8, seed=0)
    env.episode_length_buf = torch.tensor([99, 0, 50, 98, 0, 0, 0, 99])
    _, _, dones, _ = env.step(torch.zeros(8, 2))
    assert dones.tolist() == [1, 0, 0, 0, 0, 0, 0, 1]


def test_exploration_problem_and_shaping_that_spoils_the_task():
    # Random motion almost never finds the block (the task reward alone gives ~no signal).
    env = make_env(None, 512, seed=1)
    g = torch.Generator().manual_seed(1)
    eps, _ = _run(env, lambda e: torch.randn(512, 2, generator=g), 300)
    assert (eps["displacement"] > 0.2).float().mean() < 0.02
    # A scripted push solves it...
    eps_push, ret_push = _run(make_env(None, 512, seed=2), pusher, 100)
    assert eps_push["success"].float().mean() > 0.95
    finite = eps_push["completion_time"][eps_push["success"]]
    assert torch.isfinite(finite).all() and (finite > 0).all() and (finite <= 10.0).all()
    # ... while maximising the exploration reward collects more of it and fails the task.
    eps_chase, ret_chase = _run(make_env(None, 512, seed=2), chaser, 100)
    assert eps_chase["success"].float().mean() < 0.05
    assert ret_chase[1] > ret_push[1] and ret_chase[0] < 0.5 * ret_push[0]
    assert (eps_chase["outcome"] == OUTCOMES.index("timeout")).float().mean() > 0.9


def test_registry_and_options():
    cfg = default_config()
    env = registry_make_env("toy_push", cfg, 4, 0, assets_root=None, episode_length_s=2.0)
    assert env.max_episode_length == 20
    env.set_group_weights(torch.tensor([1.0, 0.0, 0.0]))
    _, rew, _, extras = env.step(torch.ones(4, 2) * 3)  # beyond the action limits
    torch.testing.assert_close(rew, extras["reward_groups"][:, 0])
    # action limits: 2 dims x excess 2 x -1.0 x dt 0.1 = -0.4; action rate adds -0.1
    torch.testing.assert_close(extras["reward_groups"][:, 2], torch.full((4,), -0.5))
    with pytest.raises(CgxError, match="unknown option"):
        make_env(None, 4, 0, friction=1.0)
    with pytest.raises(CgxError, match="episode_length_s"):
        make_env(None, 4, 0, episode_length_s=0.0)
    with pytest.raises(CgxError, match="3 weights"):
        env.set_group_weights(torch.ones(2))
    assert math.isclose(make_env(None, 4, 0, block_radius=0.3).p.block_radius, 0.3)
