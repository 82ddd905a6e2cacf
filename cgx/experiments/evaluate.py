"""Evaluation: exactly N episodes of a checkpoint, one store row per episode, repeatable.

Why a quota per env rather than "the first N episodes to end": episodes that end early (a tipover,
a collision) would be over-represented among the first to finish. Each of E envs instead
contributes a fixed number of episodes (N split as evenly as possible), counted from the env's
first episode, and the episode index is (env, k) in a fixed order. Together with a seeded env and
the mean action (default; ``deterministic=False`` samples from the policy's distribution with a
seeded generator) the same (config, seed, thread count) gives identical rows.
"""

from __future__ import annotations

import dataclasses

import json
import math
from typing import Any, Callable

import torch

from cgx.config import Config, from_raw
from cgx.errors import CgxError
from cgx.experiments import checkpoints as ck
from cgx.experiments.rollout import close_env, load_policy, max_episode_steps, pick_checkpoint, run_policy
from cgx.experiments.train import build_env
from cgx.sim.tasks.env_outcomes import declared_outcomes, outcome_names
from cgx.store import Store

EPISODE_FIELDS = ("success", "completion_time", "final_distance", "displacement", "max_tilt")


def split_quota(episodes: int, num_envs: int):
    """(quota per env, offset of each env's first episode index): N spread over E envs."""
    base, extra = divmod(episodes, num_envs)
    quota = torch.full((num_envs,), base, dtype=torch.long)
    quota[:extra] += 1
    offset = torch.cumsum(quota, 0) - quota
    return quota, offset


def collect_episodes(env: Any, policy: Any, episodes: int, deterministic: bool = True,
                     max_steps: int | None = None, task: str | None = None) -> list[dict]:
    """Step ``env`` with ``policy`` until every env has finished its quota; rows sorted by index.

    The loop is :func:`cgx.experiments.rollout.run_policy`; acceptance of finished episodes is
    tensor ops. Outcomes are named through the env's declared set (``env.outcomes``); one outside
    it is a CgxError naming ``task``, raised before any row exists.
    """
    n = env.num_envs
    quota, offset = split_quota(episodes, n)
    counts = torch.zeros(n, dtype=torch.long)
    pieces: dict[str, list] = {}
    index_pieces: list = []
    if max_steps is None:
        max_steps = (int(quota.max()) + 1) * max_episode_steps(env) + 10

    def until(steps: int, obs: Any, dones: Any, extras: dict) -> bool:
        eps = extras.get("episodes")
        if eps is not None and len(eps["env_ids"]) > 0:
            ids = eps["env_ids"].long().cpu()
            k = counts[ids]
            keep = k < quota[ids]
            if bool(keep.any()):
                counts.index_add_(0, ids[keep], torch.ones(int(keep.sum()), dtype=torch.long))
                index_pieces.append(offset[ids[keep]] + k[keep])
                for name, value in eps.items():
                    if name != "env_ids":
                        pieces.setdefault(name, []).append(torch.as_tensor(value).cpu()[keep])
        return not bool((counts < quota).any())

    run_policy(env, policy, until, deterministic=deterministic, max_steps=max_steps,
               stuck=lambda steps: f"evaluation: only {int(counts.sum())} of {episodes} episodes ended in {steps} "
                                   "steps (does the env report extras['episodes']?)")
    index = torch.cat(index_pieces)
    order = torch.argsort(index)
    cols = {name: torch.cat(vals)[order] for name, vals in pieces.items()}
    names = outcome_names(cols["outcome"].tolist(), declared_outcomes(env, task), task) if "outcome" in cols else []
    rows = []
    for j, ep_index in enumerate(index[order].tolist()):
        row: dict[str, Any] = {"episode": int(ep_index)}
        for name, col in cols.items():
            v = col[j].item()
            if name == "outcome":
                row["outcome"] = names[j]
            elif name == "success":
                row["success"] = bool(v)
            else:
                row[name] = float(v) if not isinstance(v, bool) else v
        rows.append(row)
    return rows


def evaluate_run(store: Store, run: dict, *, checkpoint: int | None = None, episodes: int | None = None,
                 deterministic: bool | None = None, num_envs: int | None = None,
                 env_factory: Callable | None = None, config: Config | None = None,
                 device: str | None = None) -> dict:
    """Evaluate a stored run's checkpoint (default: its newest) and replace its episode rows.

    Episodes default to the run's profile ``eval_episodes``; the env is seeded with
    ``seed + evaluation.seed_offset``; envs = min(episodes, the profile's num_envs) unless given.
    ``config``: the run's stored config already parsed (``cgx run``'s spec); else it is parsed from
    the row. ``device``: where the env and the policy run instead of the profile's (a run trained on
    a GPU, evaluated on a CPU; the device is not part of a run's identity). Returns {"run_id",
    "checkpoint", "episodes", "success_rate", "deterministic"}.
    """
    stored = json.loads(run["config_json"])
    cfg = config if config is not None else from_raw(stored["raw"], stored.get("source", "<store>"))
    prof = cfg.profiles[cfg.profile]
    if device is not None and device != prof.device:
        prof = dataclasses.replace(prof, device=device)
        cfg = dataclasses.replace(cfg, profiles=cfg.profiles | {cfg.profile: prof})
    if prof.device.startswith("cuda") and not torch.cuda.is_available():
        raise CgxError(f"run {run['id']}: profile {cfg.profile} runs on {prof.device!r}, and this machine has no "
                       "CUDA device: cgx eval --device cpu")
    checkpoint, checkpoint_file = pick_checkpoint(ck.list_checkpoints(run["run_dir"]), checkpoint, f"run {run['id']}",
                                                  run["run_dir"], hint=" to evaluate")
    episodes = int(episodes or prof.eval_episodes)
    if episodes < 1:
        raise CgxError(f"--episodes {episodes}: must be at least 1")
    deterministic = cfg.evaluation.deterministic if deterministic is None else deterministic
    n = int(num_envs or min(episodes, prof.num_envs))
    seed = int(run["seed"]) + cfg.evaluation.seed_offset
    torch.set_num_threads(max(1, prof.torch_threads))
    torch.manual_seed(seed)
    env = build_env(run["task"], cfg, n, seed, env_factory)
    try:
        policy = load_policy(env, stored["train_cfg"], checkpoint_file)
        torch.manual_seed(seed)  # the action noise of stochastic evaluation
        rows = collect_episodes(env, policy, episodes, deterministic, task=run["task"])
        outcomes = declared_outcomes(env, run["task"])
    finally:
        close_env(env)
    # the declared set goes with the rows: the store checks them against it and keeps it with the run
    store.write_episodes(int(run["id"]), checkpoint, deterministic, rows, outcomes=outcomes)
    succ = sum(r["success"] for r in rows) / len(rows) if rows else math.nan
    return {"run_id": int(run["id"]), "checkpoint": checkpoint, "episodes": len(rows), "success_rate": succ,
            "deterministic": deterministic}
