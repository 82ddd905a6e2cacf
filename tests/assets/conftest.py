"""Small asset sets built once per test session into a temporary folder."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


def small_config(**counts):
    """The shipped config with small per-set counts (the tests build a few objects per set)."""
    from cgx.config import default_config

    cfg = default_config().assets
    for name, n in counts.items():
        getattr(cfg.sets, name).count = n
    return cfg


@pytest.fixture(scope="session")
def small_assets(tmp_path_factory):
    """(config, root) with every set built small."""
    from cgx.assets.library import build_sets

    cfg = small_config(boxes=3, chairs_procedural=4, chairs_ikea_style=4, dishwasher=1)
    root = tmp_path_factory.mktemp("assets")
    build_sets(cfg, root, jobs=1, progress=False, only=_available_sets())
    return cfg, root


def _available_sets():
    """Sets whose generators exist in this checkout (built incrementally, one step at a time)."""
    import importlib.util

    sets = ["boxes", "chairs-procedural"]
    if importlib.util.find_spec("cgx.assets.ikea"):
        sets.append("chairs-ikea-style")
    if importlib.util.find_spec("cgx.assets.articulated"):
        sets.append("dishwasher")
    return sets


@pytest.fixture(scope="session")
def available_sets():
    return _available_sets()
