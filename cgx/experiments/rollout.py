"""Rolling out a trained policy: a stored run's env and actor, and the one loop that steps them.

Evaluation (:func:`cgx.experiments.evaluate.collect_episodes`), playback and policy export
(``cgx play``), the goals figure (``cgx report goals``) and the diagnostics all step an env with a
policy the same way: the mean action (or a sample), recurrent state reset per env on done, no
autograd. :func:`run_policy` is that loop; each caller says only when to stop and what to record.

The policy is rebuilt from a checkpoint file and the learner config stored with the run, never
from a live trainer: a run can be trained on one machine and rolled out on another.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import torch
import yaml
from rsl_rl.runners import OnPolicyRunner

from cgx.config import Config, from_raw
from cgx.errors import CgxError
from cgx.experiments import checkpoints as ck
from cgx.experiments.train import build_env
from cgx.store import Store

# until(step, obs, dones, extras) -> True to stop; called after every step
Until = Callable[[int, Any, Any, dict], bool]


def run_policy(env: Any, policy: Any, until: Until, *, deterministic: bool = True, obs: Any = None,
               max_steps: int | None = None, stuck: Callable[[int], str] | None = None) -> int:
    """Step ``env`` with ``policy`` from ``obs`` (default: the env's current observations) until
    ``until`` says so; returns the steps taken.

    ``policy(obs, stochastic_output=...)`` gives the actions (rsl_rl's MLPModel/RNNModel);
    ``deterministic`` takes the mean action. With ``max_steps``, a rollout still going after that
    many steps raises :class:`CgxError` with ``stuck(steps)`` as its message.
    """
    if obs is None:
        obs = env.get_observations()
    if hasattr(policy, "reset"):
        policy.reset()
    steps = 0
    with torch.inference_mode():
        while True:
            if max_steps is not None and steps >= max_steps:
                raise CgxError(stuck(steps) if stuck else f"the rollout did not end in {steps} steps")
            obs, _, dones, extras = env.step(policy(obs, stochastic_output=not deterministic))
            steps += 1
            if hasattr(policy, "reset"):
                policy.reset(dones)
            if until(steps, obs, dones, extras):
                return steps


def max_episode_steps(env: Any) -> int:
    """The longest episode of any of the env's envs, in control steps."""
    return int(torch.as_tensor(env.max_episode_length).max())


def load_policy(env: Any, train_cfg: dict, checkpoint_file: str | Path):
    """The actor of a checkpoint, built by rsl_rl's runner from the run's own learner config."""
    with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl prints the networks
        runner = OnPolicyRunner(env, copy.deepcopy(train_cfg), log_dir=None, device=str(env.device))
    loaded = torch.load(checkpoint_file, weights_only=False, map_location=str(env.device))
    runner.alg.load(loaded, {"actor": True, "critic": True, "optimizer": False, "iteration": False}, True)
    policy = runner.alg.get_policy()
    policy.eval()
    return policy


def pick_checkpoint(available: dict[int, Path], which: int | None, label: str, run_dir: Any,
                    hint: str = " (train it with `cgx run`)") -> tuple[int, Path]:
    """(updates, file) of checkpoint ``which`` among ``available`` (None: the newest, the largest
    number of updates done); a clear error when there is none or not that one."""
    if not available:
        raise CgxError(f"{label} ({run_dir}): no checkpoints{hint}")
    k = max(available) if which is None else which
    if k not in available:
        raise CgxError(f"{label}: no checkpoint {k} (have: {', '.join(map(str, available))})")
    return k, available[k]


@dataclass
class RunHandle:
    """Everything needed to rebuild a run's env and policy, from the store or its run folder."""

    label: str
    task: str
    method: str
    variant: str
    seed: int
    raw_config: dict
    train_cfg: dict
    run_dir: Path
    source: str = "<store>"
    _config: Config | None = None

    def config(self) -> Config:
        """The run's typed config, parsed once from the stored raw tree."""
        if self._config is None:
            self._config = from_raw(self.raw_config, self.source)
        return self._config

    def checkpoints(self) -> dict[int, Path]:
        return ck.list_checkpoints(self.run_dir)

    def checkpoint(self, which: int | None) -> tuple[int, Path]:
        return pick_checkpoint(self.checkpoints(), which, self.label, self.run_dir)


def open_run(ref: str, db: str | Path) -> RunHandle:
    """``ref``: a run id in the store ``db``, or a run folder (with config.yaml and checkpoints/)."""
    path = Path(ref)
    if path.is_dir():
        cfg_file = path / "config.yaml"
        if not cfg_file.exists():
            raise CgxError(f"{path}: not a run folder (no config.yaml)")
        data = yaml.safe_load(cfg_file.read_text())
        return RunHandle(f"run folder {path}", data["task"], data["method"], data.get("variant") or "",
                         int(data["seed"]), data["config"], data["train_cfg"], path, str(cfg_file))
    if not ref.isdigit():
        raise CgxError(f"RUN {ref!r}: give a run id from the store (see `cgx status`) or a run folder")
    with Store(db, readonly=True) as store:
        runs = store.all_runs()
    row = runs[runs["run_id"] == int(ref)]
    if row.empty:
        raise CgxError(f"{db}: no run with id {ref}")
    r = row.iloc[0]
    try:
        stored = json.loads(r["config_json"])
        raw, train_cfg = stored["raw"], stored["train_cfg"]
    except (TypeError, ValueError, KeyError):
        raise CgxError(f"{db}: run {ref} has no usable config_json (raw config and train_cfg)") from None
    return RunHandle(f"run {ref}", r["task"], r["method"], r["variant"] or "", int(r["seed"]), raw, train_cfg,
                     Path(r["run_dir"]), stored.get("source", "<store>"))


def load_env_and_policy(handle: RunHandle, checkpoint: int | None, num_envs: int, seed: int,
                        env_kwargs: dict | None = None):
    """(env, policy, checkpoint number): the run's task env (its own config) and actor.
    ``env_kwargs`` (e.g. ``assets_root``, ``episode_length_s``) go to the task's env factory."""
    k, path = handle.checkpoint(checkpoint)
    env = build_env(handle.task, handle.config(), num_envs, seed, **dict(env_kwargs or {}))
    policy = load_policy(env, handle.train_cfg, path)
    return env, policy, k


def close_env(env: Any) -> None:
    close = getattr(env, "close", None)
    if callable(close):
        close()
