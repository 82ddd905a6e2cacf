"""Gymnasium views of a cgx env, for users of SB3, CleanRL or RL Zoo (``pip install gymnasium``).

- :class:`CgxVectorEnv` is a ``gymnasium.vector.VectorEnv`` over N envs of a task. The env resets a
  finished episode inside ``step``, so the autoreset mode is *same step*: the observation returned
  for a finished env is its next episode's first, and its last one is in ``infos["final_obs"]`` (an
  object array, ``infos["_final_obs"]`` marks the envs that have one), as gymnasium's own vector
  envs do in that mode.
- :class:`CgxEnv` is a ``gymnasium.Env`` over a one-env view: gymnasium's env checker runs on it.

Observations are the actor's group (``policy``, 42 floats a frame; ``obs_group="critic"`` adds the
privileged 11), float32; actions the 10 normalised base and arm commands in [-1, 1] (the env clips
beyond); the reward the group-weighted sum (the paper's initial weights unless ``group_weights`` is
given), and ``infos["reward_groups"]`` the three group rewards. Finished episodes' outcomes are in
``infos["episode_outcome"]`` (a name per env, ``""`` where none ended), so a user's learner is
scored by the same rules as cgx's.

Why a separate module: gymnasium is an optional dependency; nothing in cgx imports this module.
"""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from cgx.sim.tasks import make_env
from cgx.sim.tasks.env_outcomes import declared_outcomes, outcome_names


def make_vector_env(task: str, config, num_envs: int, seed: int = 0, **kwargs: Any) -> "CgxVectorEnv":
    """The gymnasium vector env of ``task`` built from ``config`` (a cgx Config, e.g.
    ``cgx.config.load_config()``: experiments.yaml and its built assets); ``kwargs`` go to
    :class:`CgxVectorEnv`."""
    env = make_env(task, config, num_envs, seed)
    return CgxVectorEnv(env, **kwargs)


class CgxVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, env, obs_group: str = "policy", group_weights: Sequence[float] | None = None):
        self.env = env
        self.obs_group = obs_group
        self.num_envs = int(env.num_envs)
        self.outcomes = declared_outcomes(env)  # the names infos["episode_outcome"] holds
        if group_weights is not None:
            env.set_group_weights(torch.tensor(group_weights, dtype=torch.float32))
        env.keep_final_obs = True
        dim = int(env.get_observations()[obs_group].shape[1])
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (int(env.num_actions),), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Every env starts a new episode; ``seed`` reseeds the env's sampling (the same seed, the
        same initial states and randomised objects)."""
        super().reset(seed=seed)
        if seed is not None:
            self.env.gen.manual_seed(int(seed))
        obs, _ = self.env.reset()
        return self._obs(obs), {}

    def step(self, actions):
        a = torch.as_tensor(np.asarray(actions, dtype=np.float32)).reshape(self.num_envs, -1)
        obs, rew, dones, extras = self.env.step(a)
        truncated = extras["time_outs"].numpy().astype(bool)
        done = dones.numpy().astype(bool)
        terminated = done & ~truncated
        infos: dict[str, Any] = {"reward_groups": extras["reward_groups"].numpy().copy()}
        ep = extras["episodes"]
        outcome = np.full(self.num_envs, "", dtype=object)
        ids = ep["env_ids"].numpy()
        outcome[ids] = outcome_names(ep["outcome"].tolist(), self.outcomes)
        infos["episode_outcome"], infos["_episode_outcome"] = outcome, outcome != ""
        final = extras.get("final_obs")
        if final is not None:
            arr = np.full(self.num_envs, None, dtype=object)
            for i, o in zip(final["env_ids"].tolist(), final[self.obs_group].numpy()):
                arr[i] = o.copy()
            infos["final_obs"], infos["_final_obs"] = arr, done.copy()
        return self._obs(obs), rew.numpy().astype(np.float32).copy(), terminated, truncated, infos

    def _obs(self, obs) -> np.ndarray:
        return obs[self.obs_group].numpy().astype(np.float32, copy=True)

    def close_extras(self, **kwargs: Any) -> None:
        self.env.close()


class CgxEnv(gym.Env):
    """One env as a ``gymnasium.Env`` (a :class:`CgxVectorEnv` of one). After ``terminated`` or
    ``truncated`` the env has already begun its next episode; call ``reset`` as gymnasium expects."""

    metadata = {"render_modes": []}

    def __init__(self, env, **kwargs: Any):
        if int(env.num_envs) != 1:
            raise ValueError(f"CgxEnv wraps a one-env cgx env (got {env.num_envs}); use CgxVectorEnv")
        self.vec = CgxVectorEnv(env, **kwargs)
        self.observation_space = self.vec.single_observation_space
        self.action_space = self.vec.single_action_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs, _ = self.vec.reset(seed=seed, options=options)
        return obs[0], {}

    def step(self, action):
        obs, rew, term, trunc, infos = self.vec.step(np.asarray(action, dtype=np.float32)[None])
        info = {"reward_groups": infos["reward_groups"][0]}
        if infos["_episode_outcome"][0]:
            info["episode_outcome"] = infos["episode_outcome"][0]
            info["final_obs"] = infos["final_obs"][0]
        return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), info

    def close(self) -> None:
        self.vec.close()
