"""The results store's SQL schema: three tables, one file.

- ``runs``: id, task, method, variant ('' for none), seed, profile, config_json, config_hash,
  git_commit, git_dirty, status (pending|running|finished|failed), started_at, finished_at,
  updates, total_updates, samples, samples_per_s, train_seconds, run_dir, error, resumes,
  resumed_from, versions (JSON: the Python, mujoco, torch, rsl-rl-lib and numpy a run last trained
  with), outcomes (JSON: the outcome names the run's task declares, written with its evaluation;
  NULL: ``cgx.contracts.OUTCOMES``, the set of cgx's own tasks); UNIQUE(config_hash, seed).
- ``metrics``: run_id, update, name, value; PK(run_id, update, name).
- ``episodes``: run_id, checkpoint, episode, outcome (a name in its run's outcome set; the trigger
  below holds every insert to it), success, completion_time, final_distance, max_tilt,
  displacement, deterministic, extras_json; PK(run_id, checkpoint, episode, deterministic).

A store made by an earlier cgx is brought up to this schema when opened for writing
(:mod:`cgx.store.migrate`).
"""

from __future__ import annotations

import json
import math
from datetime import datetime, timezone
from typing import Any, Sequence

from cgx.contracts import OUTCOMES
from cgx.contracts.outcome_sets import outcome_set
from cgx.errors import CgxError

STATUSES = ("pending", "running", "finished", "failed")


def episodes_table(name: str) -> str:
    """The episodes table's CREATE statement under ``name`` (the migration builds it beside the old one)."""
    return f"""CREATE TABLE IF NOT EXISTS {name} (
        run_id INTEGER NOT NULL REFERENCES runs(id),
        checkpoint INTEGER NOT NULL,
        episode INTEGER NOT NULL,
        outcome TEXT NOT NULL,
        success INTEGER NOT NULL,
        completion_time REAL,
        final_distance REAL,
        max_tilt REAL,
        displacement REAL,
        deterministic INTEGER NOT NULL,
        extras_json TEXT NOT NULL DEFAULT '{{}}',
        PRIMARY KEY (run_id, checkpoint, episode, deterministic)
    )"""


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
        outcomes TEXT,
        UNIQUE (config_hash, seed)
    )""",
    """CREATE TABLE IF NOT EXISTS metrics (
        run_id INTEGER NOT NULL REFERENCES runs(id),
        "update" INTEGER NOT NULL,
        name TEXT NOT NULL,
        value REAL,
        PRIMARY KEY (run_id, "update", name)
    )""",
    episodes_table("episodes"),
    "CREATE INDEX IF NOT EXISTS runs_by_name ON runs (task, method, variant, seed)",
]

OUTCOME_TRIGGER = "episodes_outcome_declared"
OUTCOME_TRIGGER_SQL = f"""CREATE TRIGGER {OUTCOME_TRIGGER} BEFORE INSERT ON episodes
    WHEN NEW.outcome NOT IN (SELECT value FROM json_each(COALESCE(
        (SELECT outcomes FROM runs WHERE id = NEW.run_id), '{json.dumps(list(OUTCOMES))}')))
    BEGIN SELECT RAISE(ABORT, 'episodes.outcome is not an outcome its run declares (runs.outcomes)'); END"""
"""Holds every episode row to its run's outcome set (the CHECK on cgx's five names it replaces
could not change with the data). :meth:`cgx.store.Store.write_episodes` checks first and names
the outcome; this catches any other writer."""

RUN_KEYS = ("id", "task", "method", "variant", "seed", "profile", "config_hash", "git_commit", "git_dirty",
            "status", "started_at", "finished_at", "updates", "total_updates", "samples", "samples_per_s",
            "train_seconds", "run_dir", "error", "resumes", "resumed_from", "versions")

EPISODE_COLUMNS = ("outcome", "success", "completion_time", "final_distance", "max_tilt", "displacement")


# Each table's export order (the primary key), so the same rows give the same CSV bytes.
EXPORT_TABLES = {"runs": "id", "metrics": 'run_id, "update", name',
                 "episodes": "run_id, checkpoint, deterministic, episode"}
# Columns an export leaves out where every row is NULL: a store of cgx's own tasks exports the
# bytes it did before the column existed, and the import of such a file gives NULL back.
EXPORT_OPTIONAL = {"runs": ("outcomes",)}


def outcomes_json(outcomes: Sequence[str]) -> str | None:
    """``runs.outcomes`` for a declared set: NULL for cgx's own (OUTCOMES), else a JSON list."""
    return None if tuple(outcomes) == OUTCOMES else json.dumps(list(outcomes))


def declared(text: str | None, where: str = "runs.outcomes") -> tuple[str, ...]:
    """The outcome set a ``runs.outcomes`` cell holds (NULL: OUTCOMES)."""
    if text is None or (isinstance(text, float) and math.isnan(text)):  # NULL, or NaN from pandas
        return OUTCOMES
    try:
        names = json.loads(text)
    except (TypeError, ValueError):
        raise CgxError(f"{where} = {text!r}: not a JSON list of outcome names") from None
    return outcome_set(names, where)


def now() -> str:
    """UTC timestamp in ISO 8601, second resolution (sorts as text)."""
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def real(x: Any) -> float | None:
    """A float for SQLite, None for NaN/inf (SQLite has no NaN; NULL reads back as NaN in pandas)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


