"""Small asset sets built once per test session into a temporary folder."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def small_assets(tmp_path_factory):
    """(config, root) with every set built small."""
    from assets_helpers import small_config

    from cgx.assets.library import build_sets

    cfg = small_config(boxes=3, chairs_procedural=4, chairs_ikea_style=4, dishwasher=1)
    root = tmp_path_factory.mktemp("assets")
    build_sets(cfg, root, jobs=1, progress=False, only=_available_sets())
    return cfg, root


def _available_sets():
    from cgx.assets.library import SET_NAMES

    return list(SET_NAMES)


@pytest.fixture(scope="session")
def available_sets():
    return _available_sets()
