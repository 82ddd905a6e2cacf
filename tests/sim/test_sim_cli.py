"""``cgx env check`` runs for all three tasks and reports throughput; ``cgx env render`` fails clearly."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner


@pytest.mark.parametrize("task", ["box_push", "chair_transport", "dishwasher_open"])
def test_env_check_json(task, sim_assets):
    from cgx.cli import app

    root = sim_assets[1]
    res = CliRunner().invoke(app, ["--set", f"assets.out={root}", "env", "check", task, "-n", "4", "-k", "12", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["task"] == task and d["num_envs"] == 4 and d["num_actions"] == 10
    assert d["obs_dims"] == {"policy": 42, "critic": 53}
    assert d["env_steps_per_s"] > 0 and d["raw_steps_per_s"] > 0
    assert d["ratio"] == pytest.approx(d["env_steps_per_s"] / d["raw_steps_per_s"])
    assert set(d["reward_group_means"]) == {"task", "exploration", "regularisation"}


def test_env_check_unknown_task_is_one_line_error():
    from cgx.cli import app

    res = CliRunner().invoke(app, ["env", "check", "no_such_task", "-n", "2", "-k", "1"])
    assert res.exit_code == 2
    assert "unknown task" in res.output


def test_an_unknown_backend_is_one_line_error(sim_assets, tmp_path, monkeypatch):
    from cgx.cli import app

    root = sim_assets[1]
    res = CliRunner().invoke(app, ["--set", f"assets.out={root}", "env", "check", "box_push", "-n", "2", "-k", "1",
                                   "--backend", "physx"])
    assert res.exit_code == 2 and "unknown physics backend 'physx' (known: rollout, warp)" in res.output
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["run", "--task", "box_push", "--method", "ppo", "--profile", "smoke", "--backend", "physx"])
    assert res.exit_code == 2 and "--backend 'physx': must be one of rollout, warp" in res.output
    assert not list(tmp_path.iterdir())  # nothing written
    res = CliRunner().invoke(app, ["--set", "profiles.smoke.backend=physx", "run", "--task", "box_push", "--profile", "smoke"])
    assert res.exit_code == 2 and "profiles.smoke.backend" in res.output


def test_env_check_missing_assets_is_one_line_error(tmp_path):
    from cgx.cli import app

    res = CliRunner().invoke(app, ["--set", f"assets.out={tmp_path}", "env", "check", "box_push", "-n", "2", "-k", "1"])
    assert res.exit_code == 2
    assert "Traceback" not in res.output


@pytest.mark.parametrize("task", ["box_push", "dishwasher_open"])
def test_raw_replay_redoes_the_envs_own_physics_and_restores_it(make, task):
    """The stricter benchmark baseline replays exactly the env's steps: from each recorded state
    and its controls, the bare physics call lands where the env's step did (envs not reset)."""
    import numpy as np
    import torch

    env = make(task, num_envs=4, seed=3)
    g = torch.Generator().manual_seed(0)
    inputs, after = [], []
    for _ in range(5):
        s0 = env.state.copy()
        env.step(torch.rand(4, env.num_actions, generator=g) * 2 - 1)
        inputs.append((s0, env.ctrl.copy()))
        after.append(env.state_out[:, -1].copy())
    keep = env.state.copy(), env.ctrl.copy()
    assert env.raw_replay_seconds(inputs[-1:]) > 0
    np.testing.assert_array_equal(env.state_out[:, -1], after[-1])  # the same physics, to the bit
    np.testing.assert_array_equal(env.state, keep[0])
    np.testing.assert_array_equal(env.ctrl, keep[1])


def test_env_check_reports_the_replay_ratio(sim_assets):
    from cgx.cli import app

    root = sim_assets[1]
    res = CliRunner().invoke(app, ["--set", f"assets.out={root}", "env", "check", "box_push", "-n", "4", "-k", "12", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["raw_replay_steps_per_s"] > 0
    assert d["ratio_replay"] == pytest.approx(d["env_steps_per_s"] / d["raw_replay_steps_per_s"])


def test_a_cuda_profile_without_a_gpu_is_one_line_error(tmp_path, monkeypatch):
    """`--profile paper` runs on cuda: without one, exit 2 before anything is written."""
    import torch

    from cgx.cli import app

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["run", "--task", "box_push", "--method", "mc+ws", "--profile", "paper", "--seeds", "1"])
    assert res.exit_code == 2, res.output
    assert "profile paper: device 'cuda' (profiles.paper.device), and this machine has no CUDA device" in res.output
    assert not list(tmp_path.iterdir())  # no store, no run folder
    res = CliRunner().invoke(app, ["run", "--task", "box_push", "--method", "mc+ws", "--profile", "paper", "--seeds", "1",
                                   "--dry-run"])
    assert res.exit_code == 0 and "1 runs (dry run" in res.output  # the plan and hashes need no GPU
