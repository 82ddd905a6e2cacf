"""The gymnasium adapter (cgx.sim.gym_env): gymnasium's own env checker, and a random vector rollout."""

from __future__ import annotations

import numpy as np
import pytest
import torch

gym = pytest.importorskip("gymnasium")

from cgx.sim.gym_env import CgxEnv, CgxVectorEnv  # noqa: E402
from cgx.sim.tasks import OUTCOMES  # noqa: E402


@pytest.mark.filterwarnings("ignore::UserWarning")  # the checker's advice on unbounded Box spaces
def test_gymnasiums_env_checker_passes_on_a_one_env_view(make):
    from gymnasium.utils.env_checker import check_env

    env = CgxEnv(make("box_push", num_envs=1, episode_length_s=0.3))
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=5)
    assert env.observation_space.contains(obs) and obs.shape == (42,)


def test_a_random_vector_rollout_truncates_hands_on_final_obs_and_scores_outcomes(make):
    env = CgxVectorEnv(make("chair_transport", num_envs=4, episode_length_s=0.2), group_weights=(0.5, 0.3, 0.2))
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    obs, _ = env.reset(seed=1)
    again, _ = env.reset(seed=1)
    other, _ = env.reset(seed=2)
    assert np.array_equal(obs, again) and not np.array_equal(obs, other)
    env.reset(seed=1)
    env.action_space.seed(0)
    ended = 0
    for t in range(25):
        obs, rew, term, trunc, infos = env.step(env.action_space.sample())
        assert obs.shape == (4, 42) and obs.dtype == np.float32 and env.observation_space.contains(obs)
        assert np.allclose(rew, infos["reward_groups"] @ np.array([0.5, 0.3, 0.2], np.float32), atol=1e-6)
        done = term | trunc
        assert np.array_equal(infos["_episode_outcome"], done)  # every ended episode is scored once
        if done.any():
            ended += int(done.sum())
            assert set(infos["episode_outcome"][done]) <= set(OUTCOMES)
            assert np.array_equal(infos["_final_obs"], done)
            for i in np.flatnonzero(done):  # the episode's last observation, not the next one's first
                assert infos["final_obs"][i].shape == (42,) and not np.array_equal(infos["final_obs"][i], obs[i])
        if (t + 1) % 10 == 0:  # 0.2 s episodes: 10 control steps, a truncation unless they failed first
            assert done.all()
    assert ended >= 8
    env.close()


def test_a_vector_env_of_the_critic_group_sees_the_privileged_observations(make):
    env = CgxVectorEnv(make("box_push", num_envs=2), obs_group="critic")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, 53)
    with pytest.raises(ValueError, match="one-env"):
        CgxEnv(make("box_push", num_envs=2))
