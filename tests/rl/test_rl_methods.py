"""build_train_cfg: the complete rsl_rl train_cfg of every preset under a profile."""

import json

import pytest

from cgx.config import ProfileConfig, default_config
from cgx.errors import CgxError
from cgx.contracts import schedules
from cgx.rl.methods import PRESETS, build_train_cfg


@pytest.mark.parametrize("method", list(PRESETS))
def test_every_preset_builds_json_data_with_the_paper_ppo_numbers(method):
    cfg = build_train_cfg(method, ProfileConfig(updates=600))
    json.dumps(cfg)  # plain data: saved with the run and hashed
    alg = cfg["algorithm"]
    assert alg["class_name"] == "cgx.rl.multi_critic:MultiCriticPPO"
    assert (alg["learning_rate"], alg["gamma"], alg["lam"], alg["clip_param"], alg["desired_kl"]) == (1e-4, 0.99, 0.95, 0.2, 0.01)
    assert (alg["schedule"], alg["num_learning_epochs"], alg["num_mini_batches"]) == ("adaptive", 5, 4)
    assert alg["total_updates"] == 600 and cfg["max_iterations"] == 600
    assert alg["multi_critic"] == method.startswith("mc")
    assert cfg["obs_groups"] == {"actor": ["policy"], "critic": ["critic"]}
    assert cfg["actor"]["class_name"] == "rsl_rl.models:MLPModel" and "distribution_cfg" in cfg["actor"]
    assert "distribution_cfg" not in cfg["critic"]


def test_std_range_reaches_the_actor_and_clamps_its_std():
    from rsl_rl.modules import GaussianDistribution

    assert "std_range" not in build_train_cfg("mc", ProfileConfig())["actor"]["distribution_cfg"]  # unset: rsl_rl's
    dist_cfg = dict(build_train_cfg("mc", ProfileConfig(init_std=0.3, std_range=[0.1, 0.25]))["actor"]["distribution_cfg"])
    assert dist_cfg.pop("class_name") == "rsl_rl.modules:GaussianDistribution" and dist_cfg["std_range"] == [0.1, 0.25]
    import torch

    dist = GaussianDistribution(3, **dist_cfg)
    dist.update(torch.zeros(2, 3))
    assert torch.allclose(dist.std, torch.full((2, 3), 0.25))  # init 0.3, clamped to the max
    with torch.no_grad():
        dist.std_param.fill_(0.01)
    dist.update(torch.zeros(2, 3))
    assert torch.allclose(dist.std, torch.full((2, 3), 0.1))


def test_paper_profile_window_and_lstm_network():
    paper = default_config().profiles["paper"]
    cfg = build_train_cfg("mc+ws", paper)
    spec = cfg["algorithm"]["group_schedules"]["exploration"]
    assert schedules.window_in_updates(spec, cfg["algorithm"]["total_updates"]) == (5000.0, 10000.0)
    for part in ("actor", "critic"):
        net = cfg[part]
        assert net["class_name"] == "rsl_rl.models:RNNModel" and net["rnn_type"] == "lstm"
        assert net["rnn_hidden_dim"] == 256 and net["hidden_dims"] == [256, 128, 64] and net["activation"] == "elu"
    assert cfg["num_steps_per_env"] == 24


def test_overrides_are_checked_keys():
    cfg = build_train_cfg("mc+ws", ProfileConfig(), {"algorithm.advantage_mix": "raw",
                                                       "algorithm.group_schedules.exploration.to": 0.05})
    assert cfg["algorithm"]["advantage_mix"] == "raw"
    assert cfg["algorithm"]["group_schedules"]["exploration"]["to"] == 0.05
    assert build_train_cfg("mc", ProfileConfig(), {"advantage_std_floor": 0.1})["algorithm"]["advantage_std_floor"] == 0.1
    # Presets are not mutated by overrides.
    assert PRESETS["mc+ws"].schedules["exploration"]["to"] == 0.01
    with pytest.raises(CgxError, match="no key 'advantage_mixx'"):
        build_train_cfg("mc+ws", ProfileConfig(), {"algorithm.advantage_mixx": "raw"})
    with pytest.raises(CgxError, match="advantage_mix"):
        build_train_cfg("mc+ws", ProfileConfig(), {"algorithm.advantage_mix": "median"})
    with pytest.raises(CgxError, match="kind"):
        build_train_cfg("mc", ProfileConfig(), {"algorithm.group_schedules.task": {"kind": "cosine"}})
    with pytest.raises(CgxError, match="unknown method"):
        build_train_cfg("dqn", ProfileConfig())


def test_weights_config_sets_the_numbers_and_the_method_keeps_the_shape():
    from cgx.config import WeightsConfig
    from cgx.rl.methods import method_schedules

    # Default (None) and an empty WeightsConfig are the presets' own (paper) schedules.
    for m in PRESETS:
        assert method_schedules(m) == method_schedules(m, WeightsConfig()) == dict(PRESETS[m].schedules)
    w = WeightsConfig(initial={"task": 0.1, "exploration": 0.75}, window=(0.1, 0.3))
    ws = method_schedules("mc+ws", w)
    assert ws["task"] == {"kind": "linear", "from": 0.1, "to": 0.75, "start": 0.1, "end": 0.3, "unit": "fraction"}
    assert ws["exploration"]["from"] == 0.75 and ws["exploration"]["to"] == 0.01
    assert ws["regularisation"]["from"] == 0.15 and ws["regularisation"]["to"] == 0.24  # not named: paper's
    assert method_schedules("ppo+ws", w) == ws  # same schedule on the scalar reward
    fixed = method_schedules("mc", w)
    assert fixed == method_schedules("ppo", w) == {
        "task": {"kind": "constant", "value": 0.1}, "exploration": {"kind": "constant", "value": 0.75},
        "regularisation": {"kind": "constant", "value": 0.15}}
    noexp = method_schedules("mc+ws-noexp", w)
    assert set(noexp) == {"task", "regularisation"} and noexp["task"] == ws["task"]
    # A group whose initial and final weights agree is constant; build_train_cfg uses the weights.
    flat = WeightsConfig(final={"task": 0.75, "exploration": 0.10, "regularisation": 0.15})
    assert all(s["kind"] == "constant" for s in method_schedules("mc+ws", flat).values())
    alg = build_train_cfg("mc+ws", ProfileConfig(updates=100), None, w)["algorithm"]
    assert alg["group_schedules"] == ws
    assert schedules.weights(alg["group_schedules"], ["task", "exploration", "regularisation"], 20, 100) == \
        pytest.approx([0.425, 0.38, 0.195])
