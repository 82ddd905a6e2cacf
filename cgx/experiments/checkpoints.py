"""Checkpoint files of a run: ``<run_dir>/checkpoints/model_<updates>.pt``.

Why our own naming rather than rsl_rl's ``model_<it>.pt``: rsl_rl names a checkpoint by the
iteration *index* and re-runs that index after a resume; here the number is the count of updates
completed, the same number as the store's ``runs.updates``, ``metrics.update`` and
``episodes.checkpoint``. Writes are atomic (temporary file, fsync, rename), so a kill -9 at any
point leaves either the previous set of checkpoints or the new one, never a truncated file.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import torch

CHECKPOINT_NAME = re.compile(r"^model_(\d+)\.pt$")


def checkpoint_dir(run_dir: str | Path) -> Path:
    return Path(run_dir) / "checkpoints"


def checkpoint_path(run_dir: str | Path, updates: int) -> Path:
    return checkpoint_dir(run_dir) / f"model_{int(updates)}.pt"


def list_checkpoints(run_dir: str | Path) -> dict[int, Path]:
    """{updates: path}, ascending."""
    d = checkpoint_dir(run_dir)
    if not d.is_dir():
        return {}
    found = {int(m.group(1)): p for p in d.iterdir() if (m := CHECKPOINT_NAME.match(p.name))}
    return dict(sorted(found.items()))


def atomic_torch_save(obj: Any, path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        torch.save(obj, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_latest(run_dir: str | Path) -> tuple[int, dict] | None:
    """The newest checkpoint that loads, as (updates, loaded dict); unreadable ones are skipped."""
    for updates, path in reversed(list_checkpoints(run_dir).items()):
        try:
            return updates, torch.load(path, weights_only=False, map_location="cpu")
        except Exception:  # noqa: BLE001 - a damaged file (e.g. a disk filled up): fall back to the previous one
            continue
    return None


def clean_temporaries(run_dir: str | Path) -> None:
    d = checkpoint_dir(run_dir)
    if d.is_dir():
        for p in d.glob(".model_*.tmp"):
            p.unlink(missing_ok=True)
