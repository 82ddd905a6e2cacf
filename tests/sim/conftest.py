"""Small asset sets (built once per session into a temp folder) and env helpers for the sim tests."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def sim_assets(tmp_path_factory):
    """(config, root): the shipped config with assets.out pointing at a small built copy."""
    import torch

    torch.set_num_threads(1)
    from cgx.assets.library import build_sets
    from cgx.config import default_config

    cfg = default_config()
    s = cfg.assets.sets
    s.boxes.count, s.chairs_procedural.count, s.chairs_ikea_style.count, s.dishwasher.count = 2, 2, 2, 1
    root = tmp_path_factory.mktemp("sim_assets")
    build_sets(cfg.assets, root, jobs=1, progress=False)
    cfg.assets.out = str(root)
    return cfg, root


@pytest.fixture
def make(sim_assets):
    """make(task, num_envs=4, seed=0, **kw) -> env on the small assets."""
    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    envs = []

    def _make(task, num_envs=4, seed=0, **kw):
        env = make_env(task, cfg, num_envs, seed, assets_root=root, sim_threads=kw.pop("sim_threads", 1), **kw)
        envs.append(env)
        return env

    yield _make
    for e in envs:
        e.close()
