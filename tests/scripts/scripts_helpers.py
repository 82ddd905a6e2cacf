"""Shared by the script smoke tests (a module, not a conftest: other test folders have theirs)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EPISODE_S = 0.5
"""Episode length of the smoke run's box task: 25 control steps, so every script's episodes end soon."""
RUN_ENVS = 4
RUN_CHECKPOINT = 2
