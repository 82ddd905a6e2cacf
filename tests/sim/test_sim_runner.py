"""The MuJoCo env trains under the stock rsl_rl OnPolicyRunner with cgx's Multi-Critic PPO."""

from __future__ import annotations

import pytest
import torch


def test_runner_learns_two_updates_on_box_push(make, sim_assets):
    methods = pytest.importorskip("cgx.rl.methods")
    from rsl_rl.runners import OnPolicyRunner

    cfg = sim_assets[0]
    env = make("box_push", num_envs=8, seed=0)
    train_cfg = methods.build_train_cfg("mc+ws", cfg.profiles["smoke"])
    runner = OnPolicyRunner(env, train_cfg, log_dir=None, device="cpu")
    runner.learn(num_learning_iterations=2)
    obs = env.get_observations()
    assert torch.isfinite(obs["critic"]).all()
    assert runner.current_learning_iteration >= 1
