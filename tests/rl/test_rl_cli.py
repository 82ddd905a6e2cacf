"""``cgx methods``."""

import json

from typer.testing import CliRunner

from cgx.cli import app
from cgx.rl.methods import PPO_SETTINGS, PRESETS


def test_methods_json_lists_presets_and_paper_numbers():
    result = CliRunner().invoke(app, ["methods", "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.output)
    assert list(info["presets"]) == ["ppo", "ppo+ws", "mc", "mc+ws", "mc+ws-noexp"] == list(PRESETS)
    assert info["ppo"] == PPO_SETTINGS
    assert info["ppo"]["learning_rate"] == 1e-4 and info["ppo"]["num_mini_batches"] == 4
    assert info["window"]["paper_updates"] == [5000, 10000]
    assert info["presets"]["mc+ws"]["critic_heads"] == ["task", "exploration", "regularisation"]
    assert info["presets"]["ppo+ws"]["critic_heads"] == ["scalar"]
    assert "exploration" not in info["presets"]["mc+ws-noexp"]["schedules"]


def test_methods_table():
    result = CliRunner().invoke(app, ["methods"])
    assert result.exit_code == 0, result.output
    for name in PRESETS:
        assert name in result.output
    assert "0.1 -> 0.01" in result.output


def test_methods_show_the_configured_weights():
    result = CliRunner().invoke(app, ["--set", "weights.initial={task: 0.1, exploration: 0.75}", "methods", "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.output)
    assert info["presets"]["mc+ws"]["schedules"]["task"]["from"] == 0.1
    assert info["presets"]["ppo"]["schedules"]["exploration"] == {"kind": "constant", "value": 0.75}
    assert info["configured_weights"]["initial"]["exploration"] == 0.75
    assert info["initial_weights"]["task"] == 0.75  # the paper's numbers stay listed
    assert json.loads(CliRunner().invoke(app, ["methods", "--json"]).output)["configured_weights"] is None
    table = CliRunner().invoke(app, ["--set", "weights.final.exploration=0.05", "methods"])
    assert table.exit_code == 0 and "not the paper's weights" in table.output and "0.1 -> 0.05" in table.output
