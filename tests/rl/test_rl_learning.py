"""The learning test: on toy_push, mc+ws solves the task and mc+ws-noexp does not.

Slow (about two minutes on one core): run with ``flock /tmp/cgx-heavy.lock python -m pytest tests/rl -m slow``.
"""

import contextlib
import io

import pytest
import torch
from rsl_rl.runners import OnPolicyRunner

from cgx.config import ProfileConfig
from cgx.rl.methods import build_train_cfg
from cgx.sim.tasks.toy_push import make_env

UPDATES = 300
PROFILE = ProfileConfig(num_envs=256, num_steps_per_env=24, updates=UPDATES, network="mlp", hidden_dims=[128, 64],
                        learning_rate=1e-4)


def train_and_evaluate(method: str, seed: int = 0) -> tuple[float, dict]:
    """Train ``method`` for UPDATES updates; success rate of the mean action over 256 new episodes."""
    torch.manual_seed(seed)
    env = make_env(None, PROFILE.num_envs, seed=seed)
    with contextlib.redirect_stdout(io.StringIO()):
        runner = OnPolicyRunner(env, build_train_cfg(method, PROFILE), log_dir=None)
        runner.learn(UPDATES)
    policy = runner.get_inference_policy()
    ev = make_env(None, 256, seed=10_000 + seed)
    obs = ev.get_observations()
    with torch.inference_mode():
        for _ in range(ev.max_episode_length):
            obs, _, _, extras = ev.step(policy(obs))
    episodes = extras["episodes"]
    assert episodes["env_ids"].numel() == 256
    return episodes["success"].float().mean().item(), runner.alg.group_weights


@pytest.mark.slow
def test_contact_guidance_is_what_solves_toy_push():
    torch.set_num_threads(1)
    success, weights = train_and_evaluate("mc+ws")
    assert weights == pytest.approx({"task": 0.75, "exploration": 0.01, "regularisation": 0.24})
    assert success >= 0.8, f"mc+ws success {success:.2f}"
    success_noexp, weights_noexp = train_and_evaluate("mc+ws-noexp")
    assert weights_noexp["exploration"] == 0.0
    assert success_noexp <= 0.1, f"mc+ws-noexp success {success_noexp:.2f}"
