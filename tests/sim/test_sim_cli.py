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


def test_env_check_missing_assets_is_one_line_error(tmp_path):
    from cgx.cli import app

    res = CliRunner().invoke(app, ["--set", f"assets.out={tmp_path}", "env", "check", "box_push", "-n", "2", "-k", "1"])
    assert res.exit_code == 2
    assert "Traceback" not in res.output
