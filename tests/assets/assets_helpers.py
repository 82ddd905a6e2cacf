"""Helpers shared by the assets tests (a uniquely named module: several test folders have a
conftest.py, so importing names from "conftest" would pick whichever loaded first)."""

from __future__ import annotations


def small_config(**counts):
    """The shipped config with small per-set counts (the tests build a few objects per set)."""
    from cgx.config import default_config

    cfg = default_config().assets
    for name, n in counts.items():
        getattr(cfg.sets, name).count = n
    return cfg
