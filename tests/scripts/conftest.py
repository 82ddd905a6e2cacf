"""Fixtures of the script smoke tests: one built box, an untrained smoke-profile run with a
checkpoint (folder and store row), and a way to run a script in this process.

Why in-process (``runpy``): each script would otherwise pay the torch and MuJoCo imports again,
which is most of its cost at these sizes.
"""

from __future__ import annotations

import contextlib
import io
import os
import runpy
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from scripts_helpers import EPISODE_S, ROOT, RUN_CHECKPOINT, RUN_ENVS

os.environ.setdefault("OMP_NUM_THREADS", "1")


@dataclass
class SmokeRun:
    db: Path
    run_id: int
    run_dir: Path
    assets: Path
    action_std: float
    """The actor's std at init, as the checkpoint carries it (clamped to its range)."""


def one_object_set(tmp_path_factory, field: str, name: str) -> Path:
    """An asset root holding the generated set ``name`` (config field ``field``) with one object."""
    import torch

    from cgx.assets.library import build_sets
    from cgx.config import default_config

    torch.set_num_threads(1)
    cfg = default_config()
    getattr(cfg.assets.sets, field).count = 1
    root = tmp_path_factory.mktemp(f"{name}_assets")
    build_sets(cfg.assets, root, only=[name], jobs=1, progress=False)
    return root


@pytest.fixture(scope="session")
def box_assets(tmp_path_factory) -> Path:
    """One built box (the only set the box task needs)."""
    return one_object_set(tmp_path_factory, "boxes", "boxes")


@pytest.fixture(scope="session")
def dishwasher_assets(tmp_path_factory) -> Path:
    """One built dishwasher (the only set the dishwasher task needs)."""
    return one_object_set(tmp_path_factory, "dishwasher", "dishwasher")


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory, box_assets) -> SmokeRun:
    """An mc+ws box run at the smoke profile, never trained: its folder (config.yaml, checkpoint
    model_2.pt with the env's episodes in progress, as ``cgx run`` saves them) and its store row."""
    import torch
    import yaml
    from rsl_rl.runners import OnPolicyRunner

    from cgx.config import from_raw, resolve_raw
    from cgx.store import Store
    from cgx.rl.methods import build_train_cfg
    from cgx.sim.tasks import make_env

    tmp = tmp_path_factory.mktemp("run")
    raw, source = resolve_raw(ROOT / "experiments.yaml", {
        "profile": "smoke", "assets.out": str(box_assets), "assets.sets.boxes.count": 1,
        "tasks.box_push.episode_length_s": EPISODE_S})
    cfg = from_raw(raw, source)
    train_cfg = build_train_cfg("mc+ws", cfg.profiles["smoke"])
    run_dir = tmp / "runs" / "box_push" / "mc+ws" / "seed0"
    run_dir.mkdir(parents=True)
    identity = {"task": "box_push", "method": "mc+ws", "variant": "", "seed": 0, "profile": "smoke"}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(dict(identity, config=raw, train_cfg=train_cfg)))

    torch.manual_seed(0)
    env = make_env("box_push", cfg, RUN_ENVS, 0, sim_threads=1)
    with contextlib.redirect_stdout(io.StringIO()):
        runner = OnPolicyRunner(env, train_cfg, log_dir=None, device="cpu")
    policy = runner.alg.get_policy()
    obs = env.get_observations()
    for _ in range(3):
        with torch.inference_mode():
            action = policy(obs)
        obs, *_ = env.step(action)
    saved = runner.alg.save()
    saved.update(iter=RUN_CHECKPOINT - 1, infos={"updates": RUN_CHECKPOINT}, loop={"env": env.state_dict()})
    (run_dir / "checkpoints").mkdir()
    torch.save(saved, run_dir / "checkpoints" / f"model_{RUN_CHECKPOINT}.pt")
    env.close()

    db = tmp / "results.sqlite"
    with Store(db) as store:
        run_id, _ = store.register_run(**identity, config={"raw": raw, "source": source, "train_cfg": train_cfg},
                                       config_hash="smoke-run", total_updates=cfg.profiles["smoke"].updates,
                                       run_dir=str(run_dir))
    dist = train_cfg["actor"]["distribution_cfg"]
    low, high = dist.get("std_range", (0.0, float("inf")))
    return SmokeRun(db, run_id, run_dir, box_assets, min(max(dist["init_std"], low), high))


@pytest.fixture
def run_script(monkeypatch):
    """run_script(relative path, *args) -> (exit code, stdout): the script as ``__main__`` in this
    process, with torch's thread count put back afterwards (scripts set their own)."""
    import torch

    threads = torch.get_num_threads()

    def _run(path: str, *args) -> tuple[int, str]:
        monkeypatch.setattr(sys, "argv", [str(ROOT / path), *map(str, args)])
        out = io.StringIO()
        code = 0
        try:
            with contextlib.redirect_stdout(out):
                runpy.run_path(str(ROOT / path), run_name="__main__")
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else e.code)
        finally:
            torch.set_num_threads(threads)
        return code, out.getvalue()

    return _run
