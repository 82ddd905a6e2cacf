"""MultiCriticPPO against rsl_rl's PPO, its checkpoints, and training + export with both networks."""

import contextlib
import io

import pytest
import torch
from rsl_rl.algorithms import PPO
from rsl_rl.runners import OnPolicyRunner

from cgx.config import ProfileConfig
from cgx.errors import CgxError
from cgx.rl.methods import build_train_cfg
from cgx.rl.multi_critic import MultiCriticPPO
from cgx.sim.tasks.toy_push import make_env


def _profile(network="mlp", **kw):
    base = dict(num_envs=16, num_steps_per_env=12, updates=6, network=network, hidden_dims=[32, 32],
                rnn_hidden_dim=16, learning_rate=1e-3, save_interval=2)
    base.update(kw)
    return ProfileConfig(**base)


def _quiet(fn, *a, **kw):
    with contextlib.redirect_stdout(io.StringIO()):
        return fn(*a, **kw)


def _build(cfg, env, seed=0):
    torch.manual_seed(seed)
    cls = MultiCriticPPO if cfg["algorithm"]["class_name"].endswith("MultiCriticPPO") else PPO
    return _quiet(cls.construct_algorithm, env.get_observations(), env, cfg, "cpu")


def _stock_cfg(cfg):
    stock = {k: v for k, v in cfg.items()}
    alg = dict(cfg["algorithm"])
    for k in ("multi_critic", "groups", "group_schedules", "total_updates", "advantage_mix", "advantage_std_floor",
              "terminal_bootstrap_groups", "actor_output_init_gain"):
        alg.pop(k)
    alg["class_name"] = "rsl_rl.algorithms:PPO"
    stock["algorithm"] = alg
    stock["obs_groups"] = dict(cfg["obs_groups"])
    stock["multi_gpu"] = None
    return stock


def _record_grads(alg):
    grads = []
    step = alg.optimizer.step

    def recording_step(*a, **kw):
        grads.append([p.grad.detach().clone() for p in
                      list(alg.actor.parameters()) + list(alg.critic.parameters()) if p.grad is not None])
        return step(*a, **kw)

    alg.optimizer.step = recording_step
    return grads


@pytest.mark.parametrize("network", ["mlp", "lstm"])
def test_one_head_weight_one_reproduces_stock_ppo(network):
    """H = 1, w = 1: same returns, advantages, losses, gradients and parameters as rsl_rl's PPO."""
    torch.set_num_threads(1)
    cfg = build_train_cfg("mc", _profile(network))
    cfg["multi_gpu"] = None
    cfg["algorithm"]["groups"] = ["task"]
    cfg["algorithm"]["group_schedules"] = {"task": {"kind": "constant", "value": 1.0}}
    env = make_env(None, 16, seed=3, episode_length_s=0.7)  # time-outs inside the rollout
    mc = _build(cfg, env)
    stock = _build(_stock_cfg(cfg), env)
    assert mc.num_heads == 1
    for a, b in zip(mc.actor.state_dict().values(), stock.actor.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)

    obs = env.get_observations()
    saw_time_out = False
    with torch.inference_mode():
        for t in range(cfg["num_steps_per_env"]):
            torch.manual_seed(100 + t)
            a1 = mc.act(obs)
            torch.manual_seed(100 + t)
            a2 = stock.act(obs)
            torch.testing.assert_close(a1, a2, rtol=0, atol=0)
            obs, _, dones, extras = env.step(a1)
            saw_time_out |= bool(extras["time_outs"].any())
            mc.process_env_step(obs, torch.full_like(dones, 1e6, dtype=torch.float), dones, extras)
            stock.process_env_step(obs, extras["reward_groups"][:, 0], dones, extras)
        mc.compute_returns(obs)
        stock.compute_returns(obs)
    assert saw_time_out
    torch.testing.assert_close(mc.storage.rewards, stock.storage.rewards, rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(mc.storage.returns, stock.storage.returns, rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(mc.storage.advantages, stock.storage.advantages, rtol=1e-5, atol=1e-6)

    g_mc, g_stock = _record_grads(mc), _record_grads(stock)
    torch.manual_seed(7)
    loss_mc = mc.update()
    torch.manual_seed(7)
    loss_stock = stock.update()
    for key in ("value", "surrogate", "entropy"):
        assert loss_mc[key] == pytest.approx(loss_stock[key], rel=1e-5, abs=1e-7), key
    assert len(g_mc) == len(g_stock) == cfg["algorithm"]["num_learning_epochs"] * cfg["algorithm"]["num_mini_batches"]
    for gm, gs in zip(g_mc, g_stock):
        for a, b in zip(gm, gs):
            torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)
    for a, b in zip(mc.critic.state_dict().values(), stock.critic.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)
    assert mc.learning_rate == stock.learning_rate
    assert loss_mc["weight/task"] == 1.0 and loss_mc["weight/exploration"] == 0.0


def test_per_head_time_out_bootstrap_does_not_touch_env_buffers():
    cfg = build_train_cfg("mc", _profile())
    cfg["multi_gpu"] = None
    env = make_env(None, 16, seed=0)
    alg = _build(cfg, env)
    obs = env.get_observations()
    groups = torch.randn(16, 3)
    time_outs = torch.zeros(16, dtype=torch.bool)
    time_outs[::3] = True
    extras = {"reward_groups": groups, "time_outs": time_outs}
    original = groups.clone()
    with torch.inference_mode():
        alg.act(obs)
        values = alg.transition.values.clone()
        alg.process_env_step(obs, torch.zeros(16), time_outs.long(), extras)
    torch.testing.assert_close(groups, original, rtol=0, atol=0)
    expected = original + alg.gamma * values * time_outs.unsqueeze(1)
    torch.testing.assert_close(alg.storage.rewards[0], expected)
    assert alg.storage.values.shape == (cfg["num_steps_per_env"], 16, 3)


def test_terminal_bootstrap_groups_bootstrap_only_their_heads_at_terminations():
    cfg = build_train_cfg("mc", _profile(), {"terminal_bootstrap_groups": ["regularisation"]})
    cfg["multi_gpu"] = None
    env = make_env(None, 16, seed=0)
    alg = _build(cfg, env)
    obs = env.get_observations()
    groups = torch.randn(16, 3)
    dones = torch.zeros(16, dtype=torch.bool)
    dones[::2] = True
    time_outs = torch.zeros(16, dtype=torch.bool)
    time_outs[::4] = True  # half of the episode ends are time-outs, half terminations
    with torch.inference_mode():
        alg.act(obs)
        values = alg.transition.values.clone()
        alg.process_env_step(obs, torch.zeros(16), dones.long(), {"reward_groups": groups, "time_outs": time_outs})
    terminal = (dones & ~time_outs).float().unsqueeze(1)
    expected = groups + alg.gamma * values * time_outs.unsqueeze(1)
    expected[:, 2:] += alg.gamma * values[:, 2:] * terminal  # only the regularisation head, only at terminations
    torch.testing.assert_close(alg.storage.rewards[0], expected)
    # a single critic has no per-group head to bootstrap: refused
    cfg = build_train_cfg("ppo", _profile(), {"terminal_bootstrap_groups": ["regularisation"]})
    cfg["multi_gpu"] = None
    with pytest.raises(CgxError, match="terminal_bootstrap_groups"):
        _build(cfg, env)


def test_the_profiles_failure_bootstrap_reaches_multi_critic_heads_only():
    """profiles.*.terminal_bootstrap_groups changes MC's train config, never PPO's: the scalar-critic
    runs of a *-no-failure-bootstrap ablation train the same numbers as its base setting's (the
    reports take them from there with --variant ppo=BASE)."""
    with_fb, without = _profile(terminal_bootstrap_groups=["task", "regularisation"]), _profile()
    for method in ("ppo", "ppo+ws"):
        assert build_train_cfg(method, with_fb) == build_train_cfg(method, without)
        assert build_train_cfg(method, with_fb)["algorithm"]["terminal_bootstrap_groups"] == []
    for method in ("mc", "mc+ws", "mc+ws-noexp"):
        assert build_train_cfg(method, with_fb)["algorithm"]["terminal_bootstrap_groups"] == ["task", "regularisation"]
        assert build_train_cfg(method, without)["algorithm"]["terminal_bootstrap_groups"] == []


def test_actor_output_init_gain_centres_the_first_policy():
    env = make_env(None, 16, seed=0)
    obs = env.get_observations()
    means = {}
    for gain in (None, 0.0):
        cfg = build_train_cfg("mc", _profile(), {"actor_output_init_gain": gain})
        cfg["multi_gpu"] = None
        alg = _build(cfg, env)
        with torch.inference_mode():
            means[gain] = alg.actor(obs, stochastic_output=False)
    assert means[None].abs().max() > 1e-3  # rsl_rl's init: an offset
    assert means[0.0].abs().max() == 0.0  # gain 0: exactly action 0 for every observation


def test_single_critic_scalarises_groups_with_current_weights():
    cfg = build_train_cfg("ppo+ws", _profile(updates=3))
    cfg["multi_gpu"] = None
    env = make_env(None, 16, seed=0)
    alg = _build(cfg, env)
    assert alg.num_heads == 1 and alg.critic.mlp[-1].out_features == 1
    obs = env.get_observations()
    groups = torch.randn(16, 3)
    with torch.inference_mode():
        alg.act(obs)
        alg.process_env_step(obs, torch.zeros(16), torch.zeros(16, dtype=torch.long), {"reward_groups": groups})
    w = torch.tensor([0.75, 0.10, 0.15])
    torch.testing.assert_close(alg.storage.rewards[0, :, 0], groups @ w)
    # The env's scalar reward follows the algorithm's weights.
    torch.testing.assert_close(env.group_weights, w)


def test_single_critic_scalarises_with_the_scheduled_weights_inside_the_window():
    """ppo+ws mid-window: the scalar reward uses the interpolated weights, not the initial ones."""
    from cgx.rl.methods import group_weights

    cfg = build_train_cfg("ppo+ws", _profile(updates=30))
    cfg["multi_gpu"] = None
    env = make_env(None, 16, seed=0)
    alg = _build(cfg, env)
    alg.update_count = 15
    alg._refresh_weights()
    w = torch.tensor(group_weights("ppo+ws", 15, 30))
    assert not torch.allclose(w, torch.tensor([0.75, 0.10, 0.15]))  # really inside the window
    obs = env.get_observations()
    groups = torch.randn(16, 3)
    with torch.inference_mode():
        alg.act(obs)
        alg.process_env_step(obs, torch.zeros(16), torch.zeros(16, dtype=torch.long), {"reward_groups": groups})
    torch.testing.assert_close(alg.storage.rewards[0, :, 0], groups @ w)
    torch.testing.assert_close(env.group_weights, w)


def _runner(method, network="mlp", updates=6, seed=0, log_dir=None, **kw):
    cfg = build_train_cfg(method, _profile(network, updates=updates, **kw))
    torch.manual_seed(seed)
    env = make_env(None, 16, seed=seed)
    return _quiet(OnPolicyRunner, env, cfg, log_dir=log_dir)


def test_checkpoint_keeps_update_counter_and_weights(tmp_path):
    torch.set_num_threads(1)
    runner = _runner("mc+ws", updates=6)
    _quiet(runner.learn, 4)
    alg = runner.alg
    assert alg.update_count == 4
    # 6-update run, window 2..4: at update 4 the schedule is finished.
    assert alg.group_weights == pytest.approx({"task": 0.75, "exploration": 0.01, "regularisation": 0.24})
    path = tmp_path / "model.pt"
    runner.save(str(path))

    fresh = _runner("mc+ws", updates=6, seed=1)
    assert fresh.alg.update_count == 0 and fresh.alg.group_weights["exploration"] == pytest.approx(0.10)
    fresh.load(str(path))
    assert fresh.alg.update_count == 4
    assert fresh.alg.group_weights == pytest.approx(alg.group_weights)
    assert fresh.env.group_weights.tolist() == pytest.approx([0.75, 0.01, 0.24])
    for a, b in zip(fresh.alg.critic.state_dict().values(), alg.critic.state_dict().values()):
        torch.testing.assert_close(a, b)
    # The runner's iteration index is not the clock: one more learn() is one more update.
    _quiet(fresh.learn, 1)
    assert fresh.alg.update_count == 5
    # Loading without the counter leaves it alone.
    other = _runner("mc+ws", updates=6, seed=2)
    other.load(str(path), load_cfg={"actor": True, "critic": True, "update_count": False})
    assert other.alg.update_count == 0
    # A checkpoint of another method is refused with a one-line reason.
    noexp = _runner("mc+ws-noexp", updates=6)
    with pytest.raises(CgxError, match="groups"):
        noexp.load(str(path))


@pytest.mark.parametrize("method", ["mc+ws", "ppo"])
def test_std_schedule_sets_the_action_std_at_every_update_and_after_a_load(method, tmp_path):
    torch.set_num_threads(1)
    spec = {"kind": "linear", "from": 0.2, "to": 0.05, "start": 2, "end": 4, "unit": "updates"}
    runner = _runner(method, updates=6, init_std=0.3, std_schedule=spec)
    dist = runner.alg.actor.distribution
    assert not dist.std_param.requires_grad
    stds = [float(dist.std_param[0])]
    for _ in range(5):
        _quiet(runner.learn, 1)
        stds.append(float(dist.std_param[0]))
    assert stds == pytest.approx([0.2, 0.2, 0.2, 0.125, 0.05, 0.05])  # the value at updates 0..5
    dist.update(torch.zeros(2, runner.env.num_actions))
    assert torch.allclose(dist.std, torch.full((2, runner.env.num_actions), 0.05))  # no clamp to std_range in between
    path = tmp_path / "model.pt"
    runner.save(str(path))
    fresh = _runner(method, updates=6, seed=1, init_std=0.3, std_schedule=spec)
    assert float(fresh.alg.actor.distribution.std_param[0]) == pytest.approx(0.2)
    fresh.load(str(path))
    assert float(fresh.alg.actor.distribution.std_param[0]) == pytest.approx(0.05)


@pytest.mark.parametrize("network", ["mlp", "lstm"])
def test_train_a_few_iterations_and_export_jit(network, tmp_path):
    torch.set_num_threads(1)
    runner = _runner("mc+ws", network=network, updates=3)
    before = [p.clone() for p in runner.alg.critic.parameters()]
    _quiet(runner.learn, 3)
    assert runner.alg.update_count == 3
    assert any(not torch.equal(a, b) for a, b in zip(before, runner.alg.critic.parameters()))
    assert runner.alg.critic.is_recurrent == (network == "lstm")
    runner.export_policy_to_jit(str(tmp_path), "policy.pt")
    jit = torch.jit.load(str(tmp_path / "policy.pt"))
    obs = runner.env.get_observations()["policy"]
    policy = runner.get_inference_policy()
    if network == "mlp":
        with torch.inference_mode():
            torch.testing.assert_close(jit(obs), policy(runner.env.get_observations()))
    else:
        out = jit(obs[:1])
        assert out.shape == (1, 2) and torch.isfinite(out).all()
        jit.reset()


def test_loss_dict_has_per_head_losses_and_weights(tmp_path):
    torch.set_num_threads(1)
    runner = _runner("mc+ws", updates=2, log_dir=str(tmp_path))
    losses = []
    update = runner.alg.update
    runner.alg.update = lambda: losses.append(update()) or losses[-1]
    _quiet(runner.learn, 2)
    d = losses[-1]
    for g in ("task", "exploration", "regularisation"):
        assert f"value/{g}" in d and f"weight/{g}" in d and f"adv_std/{g}" in d
    w = torch.tensor([0.75, 0.10, 0.15])
    first = losses[0]
    heads = torch.tensor([first[f"value/{g}"] for g in ("task", "exploration", "regularisation")])
    assert first["value"] == pytest.approx(float((heads * w).sum()), rel=1e-5)
    assert any(p.name.startswith("events.out.tfevents") for p in tmp_path.iterdir())


def test_bad_algorithm_options_are_refused():
    env = make_env(None, 16, seed=0)
    for key, value, match in [("advantage_mix", "median", "advantage_mix"),
                              ("normalize_advantage_per_mini_batch", True, "per_mini_batch"),
                              ("advantage_std_floor", -1.0, "std_floor")]:
        cfg = build_train_cfg("mc", _profile())
        cfg["multi_gpu"] = None
        cfg["algorithm"][key] = value
        with pytest.raises(CgxError, match=match):
            _build(cfg, env)
