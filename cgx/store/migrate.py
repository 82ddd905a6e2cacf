"""A store made by an earlier cgx, brought up to the schema when it is opened for writing.

Each step looks at the file first, so a current store costs a few catalogue reads, and all of
them run in the caller's transaction: a migration that is interrupted leaves the store as it was.

- ``runs.versions`` and ``runs.outcomes`` were added after stores existed: ALTER TABLE appends
  them (NULL for every stored run), in the order a new store has them.
- ``episodes.outcome`` was held to cgx's five names by a CHECK constraint, which SQLite cannot
  drop and which would refuse a task's own outcomes. The table is rebuilt without it: the rows are
  copied in primary-key order into a new table of the same columns, the old table dropped and the
  new one renamed. Same columns, same order, same rows: an export gives the same bytes after.
- The trigger that holds each episode to its run's outcome set is created where it is missing,
  and written again where it was built from another :data:`cgx.contracts.OUTCOMES`.
"""

from __future__ import annotations

import re
from typing import Any

from cgx.store.schema import OUTCOME_TRIGGER, OUTCOME_TRIGGER_SQL, episodes_table

ADDED_RUN_COLUMNS = ("versions", "outcomes")
_OUTCOME_CHECK = re.compile(r"CHECK\s*\(\s*outcome\s+IN\b", re.IGNORECASE)
_REBUILT = "episodes_rebuilt"


def _columns(db: Any, table: str) -> list[str]:
    return [c[1] for c in db.execute(f"PRAGMA table_info({table})").fetchall()]


def _sql(db: Any, kind: str, name: str) -> str | None:
    row = db.execute("SELECT sql FROM sqlite_master WHERE type = ? AND name = ?", [kind, name]).fetchone()
    return row[0] if row else None


def migrate(db: Any) -> list[str]:
    """Bring the store behind ``db`` (a connection or sqlite-utils Database, inside a write
    transaction, after the schema's CREATE ... IF NOT EXISTS) up to date; returns what was done."""
    done = []
    have = _columns(db, "runs")
    for col in ADDED_RUN_COLUMNS:
        if col not in have:
            db.execute(f"ALTER TABLE runs ADD COLUMN {col} TEXT")
            done.append(f"runs.{col} added")
    if _OUTCOME_CHECK.search(_sql(db, "table", "episodes") or ""):
        rebuild_episodes(db)
        done.append("episodes rebuilt without the CHECK on outcome")
    if (_sql(db, "trigger", OUTCOME_TRIGGER) or "") != OUTCOME_TRIGGER_SQL:
        db.execute(f"DROP TRIGGER IF EXISTS {OUTCOME_TRIGGER}")
        db.execute(OUTCOME_TRIGGER_SQL)
        done.append(f"trigger {OUTCOME_TRIGGER} written")
    return done


def rebuild_episodes(db: Any) -> None:
    """The episodes table again, without its CHECK constraint: every row and the primary key kept."""
    db.execute(f"DROP TABLE IF EXISTS {_REBUILT}")
    db.execute(episodes_table(_REBUILT))
    cols = ", ".join(f'"{c}"' for c in _columns(db, _REBUILT) if c in set(_columns(db, "episodes")))
    db.execute(f"INSERT INTO {_REBUILT} ({cols}) SELECT {cols} FROM episodes "
               "ORDER BY run_id, checkpoint, deterministic, episode")
    db.execute("DROP TABLE episodes")
    db.execute(f"ALTER TABLE {_REBUILT} RENAME TO episodes")
