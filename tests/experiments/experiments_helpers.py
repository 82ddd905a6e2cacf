"""Shared by the experiment-manager tests (a module, not a conftest: other test folders have theirs)."""

from __future__ import annotations

from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]


def write_config(tmp_path: Path, also_stochastic: bool = False, **smoke) -> Path:
    """experiments.yaml plus a toy_push task whose 2 s episodes end inside a smoke run; ``cgx run``
    evaluates with the mean action only unless ``also_stochastic`` (the episode counts below)."""
    raw = yaml.safe_load((ROOT / "experiments.yaml").read_text())
    raw["evaluation"]["also_stochastic"] = also_stochastic
    raw["tasks"]["toy_push"] = {"sets": [], "episode_length_s": 2.0, "goal_radius": 1.0}
    raw["profiles"]["smoke"].update(smoke)
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def die_on_seed_1(spec_json: dict, db_path: str, no_eval: bool = False, eval_kwargs: dict | None = None,
                  deadline: float | None = None) -> dict:
    """A pool worker that kills its process for seed 1 (as the OOM killer would) and trains the rest."""
    import os

    from cgx.experiments.executors import run_one

    if spec_json["seed"] == 1:
        os._exit(9)
    return run_one(spec_json, db_path, no_eval, eval_kwargs, deadline)
