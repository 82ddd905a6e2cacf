"""The results store's SQL schema: three tables, one file.

- ``runs``: id, task, method, variant ('' for none), seed, profile, config_json, config_hash,
  git_commit, git_dirty, status (pending|running|finished|failed), started_at, finished_at,
  updates, total_updates, samples, samples_per_s, train_seconds, run_dir, error, resumes,
  resumed_from, versions (JSON: the Python, mujoco, torch, rsl-rl-lib and numpy a run last trained
  with; a store made before the column existed gains it when opened); UNIQUE(config_hash, seed).
- ``metrics``: run_id, update, name, value; PK(run_id, update, name).
- ``episodes``: run_id, checkpoint, episode, outcome (a name in ``cgx.contracts.OUTCOMES``),
  success, completion_time, final_distance, max_tilt, displacement, deterministic, extras_json;
  PK(run_id, checkpoint, episode, deterministic).
"""

from __future__ import annotations

import math
from datetime import datetime, timezone
from typing import Any

from cgx.contracts import OUTCOMES

STATUSES = ("pending", "running", "finished", "failed")

SCHEMA = [
    """CREATE TABLE IF NOT EXISTS runs (
        id INTEGER PRIMARY KEY,
        task TEXT NOT NULL,
        method TEXT NOT NULL,
        variant TEXT NOT NULL DEFAULT '',
        seed INTEGER NOT NULL,
        profile TEXT NOT NULL,
        config_json TEXT NOT NULL,
        config_hash TEXT NOT NULL,
        git_commit TEXT,
        git_dirty INTEGER,
        status TEXT NOT NULL DEFAULT 'pending'
            CHECK (status IN ('pending', 'running', 'finished', 'failed')),
        started_at TEXT,
        finished_at TEXT,
        updates INTEGER NOT NULL DEFAULT 0,
        total_updates INTEGER NOT NULL DEFAULT 0,
        samples INTEGER NOT NULL DEFAULT 0,
        samples_per_s REAL,
        train_seconds REAL NOT NULL DEFAULT 0,
        run_dir TEXT,
        error TEXT,
        resumes INTEGER NOT NULL DEFAULT 0,
        resumed_from INTEGER,
        versions TEXT,
        UNIQUE (config_hash, seed)
    )""",
    """CREATE TABLE IF NOT EXISTS metrics (
        run_id INTEGER NOT NULL REFERENCES runs(id),
        "update" INTEGER NOT NULL,
        name TEXT NOT NULL,
        value REAL,
        PRIMARY KEY (run_id, "update", name)
    )""",
    """CREATE TABLE IF NOT EXISTS episodes (
        run_id INTEGER NOT NULL REFERENCES runs(id),
        checkpoint INTEGER NOT NULL,
        episode INTEGER NOT NULL,
        outcome TEXT NOT NULL
            CHECK (outcome IN (""" + ", ".join(f"'{o}'" for o in OUTCOMES) + """)),
        success INTEGER NOT NULL,
        completion_time REAL,
        final_distance REAL,
        max_tilt REAL,
        displacement REAL,
        deterministic INTEGER NOT NULL,
        extras_json TEXT NOT NULL DEFAULT '{}',
        PRIMARY KEY (run_id, checkpoint, episode, deterministic)
    )""",
    "CREATE INDEX IF NOT EXISTS runs_by_name ON runs (task, method, variant, seed)",
]

RUN_KEYS = ("id", "task", "method", "variant", "seed", "profile", "config_hash", "git_commit", "git_dirty",
            "status", "started_at", "finished_at", "updates", "total_updates", "samples", "samples_per_s",
            "train_seconds", "run_dir", "error", "resumes", "resumed_from", "versions")

EPISODE_COLUMNS = ("outcome", "success", "completion_time", "final_distance", "max_tilt", "displacement")


# Each table's export order (the primary key), so the same rows give the same CSV bytes.
EXPORT_TABLES = {"runs": "id", "metrics": 'run_id, "update", name',
                 "episodes": "run_id, checkpoint, deterministic, episode"}


def now() -> str:
    """UTC timestamp in ISO 8601, second resolution (sorts as text)."""
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def real(x: Any) -> float | None:
    """A float for SQLite, None for NaN/inf (SQLite has no NaN; NULL reads back as NaN in pandas)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


