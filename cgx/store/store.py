"""The SQLite results store: every run, its per-update metrics and its evaluation episodes.

One file (default ``results.sqlite``) that training writes and reports read, so a user can train on
one machine and report anywhere the file is. Why the care with locking: several training processes
(``--jobs J``, Slurm array tasks on a shared file system) write at once. The store therefore uses

- WAL mode, so readers (``cgx status``, the progress bar) never block writers;
- ``BEGIN IMMEDIATE`` for every write transaction, so a writer takes the write lock up front and
  waits on the busy timeout instead of failing with "database is locked" on a lock upgrade;
- one transaction per logical write (an update's metrics, an evaluation's episodes), so an
  interrupted process leaves either all or none of it.

Primary keys make every write idempotent (re-doing update k after a resume replaces its rows), so a
resumed run never holds a row twice.

The schema is in :mod:`cgx.store.schema`; reading with a :class:`~cgx.store.reader.Selection` is
:mod:`cgx.store.reader`, CSV export and import :mod:`cgx.store.transfer`.
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
import time
from pathlib import Path
from typing import Any, Iterable, Iterator

import pandas as pd
import sqlite_utils

from cgx.contracts.outcome_sets import outcome_set
from cgx.errors import CgxError
from cgx.store.migrate import migrate
from cgx.store.reader import Reader, latest_checkpoint_rows
from cgx.store.schema import EPISODE_COLUMNS, RUN_KEYS, SCHEMA, declared, now, outcomes_json
from cgx.store.schema import real as _real
from cgx.store.transfer import Transfer

class Store(Reader, Transfer):
    """The results store at ``path`` (created with its schema on first open).

    Writes: :meth:`register_run`, :meth:`start_run`, :meth:`record_update`, :meth:`truncate_metrics`,
    :meth:`write_episodes`, :meth:`finish_run`, :meth:`fail_run`, :meth:`reset_run`.
    Reads: :meth:`get_run`, :meth:`find_run`, :meth:`select_runs`, :meth:`runs_df`,
    :meth:`metrics_df`, :meth:`episodes_df`, :meth:`export_csv`; :meth:`import_csv` reads an export back.
    """

    def __init__(self, path: str | Path, timeout: float = 120.0, readonly: bool = False):
        """``readonly``: the store must exist and is never written (the reports); otherwise it is
        created with its schema if missing (training, evaluation, import)."""
        self.path = Path(path)
        if readonly:
            self._open_readonly()
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.conn = sqlite3.connect(str(self.path), timeout=timeout, check_same_thread=False)
        self.db = sqlite_utils.Database(self.conn)
        self._retry(lambda: self.db.execute("PRAGMA journal_mode=WAL").fetchall())
        self.db.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
        self.db.execute("PRAGMA synchronous=NORMAL")  # safe with WAL: a crash loses no committed tx
        with self.write():
            for stmt in SCHEMA:
                self.db.execute(stmt)
            migrate(self.db)  # a store of an earlier cgx: its added columns, episodes without the CHECK
        self.tables = {"runs", "metrics", "episodes"}

    def _open_readonly(self) -> None:
        if not self.path.exists():
            raise CgxError(f"{self.path}: no results store here (train with `cgx run`, or name one with --db)")
        try:
            self.conn = sqlite3.connect(f"file:{self.path.resolve()}?mode=ro", uri=True)
            tables = {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.DatabaseError as err:
            raise CgxError(f"{self.path}: not a readable SQLite results store ({err})") from None
        if "runs" not in tables:
            raise CgxError(f"{self.path}: not a cgx results store (no 'runs' table)")
        self.tables = tables
        self.db = sqlite_utils.Database(self.conn)

    # ------------------------------------------------------------------ plumbing

    @staticmethod
    def _retry(fn, tries: int = 50):
        """Run ``fn`` retrying on "database is locked" (only needed for pragmas outside a tx)."""
        for i in range(tries):
            try:
                return fn()
            except sqlite3.OperationalError as err:
                if "locked" not in str(err) or i == tries - 1:
                    raise
                time.sleep(0.05 * (i + 1))

    @contextlib.contextmanager
    def write(self) -> Iterator[sqlite_utils.Database]:
        """A write transaction taking the write lock at BEGIN (waits on the busy timeout)."""
        if self.db.conn.in_transaction:  # nested: sqlite-utils uses a savepoint
            with self.db.atomic():
                yield self.db
            return
        self._retry(lambda: self.db.execute("BEGIN IMMEDIATE"))
        try:
            yield self.db
        except BaseException:
            self.db.rollback()
            raise
        else:
            self.db.execute("COMMIT")

    def close(self) -> None:
        self.db.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # ------------------------------------------------------------------ runs

    def get_run(self, run_id: int) -> dict | None:
        rows = list(self.db["runs"].rows_where("id = ?", [run_id]))
        return rows[0] if rows else None

    def find_run(self, config_hash: str, seed: int) -> dict | None:
        rows = list(self.db["runs"].rows_where("config_hash = ? AND seed = ?", [config_hash, seed]))
        return rows[0] if rows else None

    def register_run(self, *, task: str, method: str, variant: str, seed: int, profile: str, config: dict,
                     config_hash: str, total_updates: int, run_dir: str, force: bool = False) -> tuple[int, str]:
        """Make sure a row exists for (config_hash, seed); return ``(run_id, action)``.

        action: ``"new"`` (no row before), ``"skip"`` (finished and not forced), ``"resume"`` (a row
        that is pending, running (an interrupted process) or failed: continue it), ``"restart"``
        (``force``: metrics and episodes deleted, the row back to pending).
        """
        with self.write():
            row = self.find_run(config_hash, seed)
            if row is None:
                self.db["runs"].insert({
                    "task": task, "method": method, "variant": variant, "seed": seed, "profile": profile,
                    "config_json": json.dumps(config, sort_keys=True, default=str), "config_hash": config_hash,
                    "status": "pending", "total_updates": total_updates, "run_dir": run_dir,
                })
                return int(self.find_run(config_hash, seed)["id"]), "new"
            run_id = int(row["id"])
            if force:
                self.reset_run(run_id)
                self.db["runs"].update(run_id, {"run_dir": run_dir, "total_updates": total_updates})
                return run_id, "restart"
            if row["status"] == "finished":
                return run_id, "skip"
            self.db["runs"].update(run_id, {"run_dir": run_dir, "total_updates": total_updates})
            return run_id, "resume"

    def reset_run(self, run_id: int) -> None:
        """Forget a run's results (``--force``): metrics and episodes deleted, counters zeroed."""
        with self.write():
            self.db.execute("DELETE FROM metrics WHERE run_id = ?", [run_id])
            self.db.execute("DELETE FROM episodes WHERE run_id = ?", [run_id])
            self.db["runs"].update(run_id, {
                "status": "pending", "started_at": None, "finished_at": None, "updates": 0, "samples": 0,
                "samples_per_s": None, "train_seconds": 0.0, "error": None, "resumes": 0, "resumed_from": None,
            })

    def start_run(self, run_id: int, *, git_commit: str | None, git_dirty: bool | None,
                  resumed_from: int = 0, updates: int = 0, samples: int = 0,
                  versions: dict[str, str] | None = None, config: dict | None = None) -> dict:
        """Mark a run as running (by this process) at ``updates`` done; returns the row as it was
        (so the caller can compare the ``versions`` it last trained with). ``config`` replaces
        ``config_json`` (same hash: e.g. the thread counts a parallel sweep capped)."""
        with self.write():
            row = self.get_run(run_id)
            if row is None:
                raise KeyError(f"no run with id {run_id} in {self.path}")
            patch: dict[str, Any] = {"status": "running", "error": None, "updates": updates, "samples": samples,
                                     "finished_at": None}
            if not row["started_at"]:
                patch["started_at"] = now()
            if git_commit is not None:
                patch["git_commit"], patch["git_dirty"] = git_commit, int(bool(git_dirty))
            if versions is not None:
                patch["versions"] = json.dumps(versions, sort_keys=True)
            if config is not None:
                patch["config_json"] = json.dumps(config, sort_keys=True, default=str)
            if resumed_from > 0:
                patch["resumes"] = int(row["resumes"] or 0) + 1
                patch["resumed_from"] = resumed_from
            self.db["runs"].update(run_id, patch)
            # Rows past the checkpoint we resume from are re-done; drop them now so the store never
            # shows updates the current weights have not seen.
            self.db.execute('DELETE FROM metrics WHERE run_id = ? AND "update" > ?', [run_id, updates])
            return row

    def record_update(self, run_id: int, update: int, metrics: dict[str, float], *, samples: int,
                      samples_per_s: float | None, train_seconds: float) -> None:
        """One learning update done: its metrics and the run's counters, in one transaction."""
        rows = [{"run_id": run_id, "update": update, "name": k, "value": _real(v)} for k, v in metrics.items()]
        with self.write():
            if rows:
                self.db["metrics"].upsert_all(rows, pk=("run_id", "update", "name"))
            self.db["runs"].update(run_id, {"updates": update, "samples": samples,
                                            "samples_per_s": _real(samples_per_s), "train_seconds": train_seconds})

    def truncate_metrics(self, run_id: int, after_update: int) -> None:
        with self.write():
            self.db.execute('DELETE FROM metrics WHERE run_id = ? AND "update" > ?', [run_id, after_update])

    def write_episodes(self, run_id: int, checkpoint: int, deterministic: bool, episodes: Iterable[dict],
                       outcomes: Iterable[str] | None = None) -> int:
        """Replace the evaluation of (run, checkpoint, deterministic) with ``episodes`` (atomically).

        Each episode dict holds ``episode`` (index), the columns in EPISODE_COLUMNS (``outcome`` as a
        name in the run's outcome set) and any task extras, which go to ``extras_json``.
        ``outcomes``: the set the evaluated env declares, kept as the run's (``runs.outcomes``);
        None keeps the run's (cgx.contracts.OUTCOMES for a run that never declared one). An
        outcome outside the set is a CgxError naming the run, its task and the outcome, and
        nothing is written.
        """
        rows = []
        for ep in episodes:
            ep = dict(ep)
            row = {"run_id": run_id, "checkpoint": int(checkpoint), "episode": int(ep.pop("episode")),
                   "deterministic": int(bool(deterministic)), "outcome": str(ep.pop("outcome")),
                   "success": int(bool(ep.pop("success")))}
            for col in EPISODE_COLUMNS[2:]:
                row[col] = _real(ep.pop(col, None))
            row["extras_json"] = json.dumps({k: _real(v) if isinstance(v, (int, float)) else v
                                             for k, v in sorted(ep.items())})
            rows.append(row)
        with self.write():
            allowed = self._declare_outcomes(run_id, checkpoint, deterministic, outcomes)
            stray = next((r["outcome"] for r in rows if r["outcome"] not in allowed), None)
            if stray is not None:
                raise CgxError(f"{self._run_name(run_id)}: outcome {stray!r} is not one its task declares "
                               f"({', '.join(allowed)}); no episode of this evaluation was written")
            self.db.execute("DELETE FROM episodes WHERE run_id = ? AND checkpoint = ? AND deterministic = ?",
                            [run_id, int(checkpoint), int(bool(deterministic))])
            if rows:
                self.db["episodes"].insert_all(rows)
        return len(rows)

    def _run_name(self, run_id: int) -> str:
        row = self.db.execute("SELECT task FROM runs WHERE id = ?", [run_id]).fetchone()
        return f"run {run_id} ({row[0]})" if row else f"run {run_id}"

    def run_outcomes(self, run_id: int) -> tuple[str, ...]:
        """The outcome set of a run: what its task declared at its evaluation (``runs.outcomes``)."""
        row = self.db.execute("SELECT outcomes FROM runs WHERE id = ?", [run_id]).fetchone()
        return declared(row[0] if row else None, f"{self._run_name(run_id)}: runs.outcomes")

    def _declare_outcomes(self, run_id: int, checkpoint: int, deterministic: bool,
                          outcomes: Iterable[str] | None) -> tuple[str, ...]:
        """The set ``write_episodes`` checks against; a given one becomes the run's, if the run's
        other evaluations (other checkpoints, the other rule) end in outcomes it declares too."""
        current = self.run_outcomes(run_id)
        if outcomes is None:
            return current
        new = outcome_set(tuple(outcomes), f"{self._run_name(run_id)}: the declared outcomes")
        if new != current:
            kept = self.db.execute(
                "SELECT DISTINCT outcome FROM episodes WHERE run_id = ? AND NOT (checkpoint = ? AND deterministic = ?)",
                [run_id, int(checkpoint), int(bool(deterministic))]).fetchall()
            gone = [o for (o,) in kept if o not in new]
            if gone:
                raise CgxError(f"{self._run_name(run_id)}: its stored episodes end in {gone[0]!r}, which its task no "
                               f"longer declares ({', '.join(new)}); re-run it with --force")
            self.db.execute("UPDATE runs SET outcomes = ? WHERE id = ?", [outcomes_json(new), run_id])
        return new

    def finish_run(self, run_id: int) -> None:
        with self.write():
            self.db["runs"].update(run_id, {"status": "finished", "finished_at": now(), "error": None})

    def fail_run(self, run_id: int, error: str) -> None:
        with self.write():
            self.db["runs"].update(run_id, {"status": "failed", "finished_at": now(), "error": error[:2000]})

    def set_run_fields(self, run_id: int, **fields: Any) -> None:
        """Set columns of one run row (e.g. ``error`` of an interrupted run, ``run_dir`` of a carried one)."""
        unknown = sorted(set(fields) - set(RUN_KEYS))
        if unknown:
            raise KeyError(f"runs has no column {unknown[0]!r}")
        with self.write():
            self.db["runs"].update(run_id, fields)

    # ------------------------------------------------------------------ queries

    def episode_count(self, run_id: int) -> int:
        """Evaluation episodes stored for the run (every checkpoint and rule)."""
        return int(self.db.execute("SELECT COUNT(*) FROM episodes WHERE run_id = ?", [run_id]).fetchone()[0])

    def evaluations(self) -> dict[tuple[int, int], dict[int, tuple[int, float]]]:
        """{(run id, deterministic 0/1): {checkpoint: (episodes, success rate)}} of every evaluation."""
        out: dict[tuple[int, int], dict[int, tuple[int, float]]] = {}
        for run_id, det, ckpt, n, succ in self.db.execute(
                """SELECT run_id, deterministic, checkpoint, COUNT(*), AVG(success) FROM episodes
                   GROUP BY run_id, deterministic, checkpoint""").fetchall():
            out.setdefault((run_id, int(det)), {})[int(ckpt)] = (n, succ)
        return out

    def latest_metric(self, run_ids: Iterable[int], name: str) -> dict[int, float]:
        """{run id: the value of metric ``name`` at the run's last update that logged it}."""
        ids = list(run_ids)
        if not ids:
            return {}
        marks = ", ".join("?" * len(ids))
        return dict(self.db.execute(
            f"""SELECT run_id, value FROM metrics m WHERE name = ? AND run_id IN ({marks})
                AND "update" = (SELECT MAX("update") FROM metrics m2 WHERE m2.run_id = m.run_id
                AND m2.name = m.name)""", [name, *ids]).fetchall())

    def select_runs(self, *, task: Iterable[str] | None = None, method: Iterable[str] | None = None,
                    variant: Iterable[str] | None = None, seed: Iterable[int] | None = None,
                    profile: Iterable[str] | None = None, status: Iterable[str] | None = None,
                    ids: Iterable[int] | None = None) -> list[dict]:
        """Runs matching every given filter (each a collection of allowed values), ordered by id."""
        where, args = [], []
        for col, values in (("task", task), ("method", method), ("variant", variant), ("seed", seed),
                            ("profile", profile), ("status", status), ("id", ids)):
            if values is None:
                continue
            values = list(values)
            if not values:
                continue
            where.append(f"{col} IN ({', '.join('?' * len(values))})")
            args.extend(values)
        return list(self.db["runs"].rows_where(" AND ".join(where) or None, args or None, order_by="id"))

    def runs_df(self, with_config: bool = False):
        """All runs as a DataFrame (``config_json`` only with ``with_config``), plus the latest
        training ``success_rate`` metric as ``train_success``."""
        cols = ", ".join(f"r.{k}" for k in RUN_KEYS) + (", r.config_json" if with_config else "")
        sql = f"""SELECT {cols}, (SELECT m.value FROM metrics m WHERE m.run_id = r.id AND m.name = 'success_rate'
                  ORDER BY m."update" DESC LIMIT 1) AS train_success FROM runs r ORDER BY r.id"""
        df = pd.read_sql_query(sql, self.db.conn)
        for col in ("samples_per_s", "train_seconds", "train_success"):
            df[col] = df[col].astype(float)
        return df

    def metrics_df(self, names: Iterable[str] | None = None, run_ids: Iterable[int] | None = None):
        """Long table: run_id, task, method, variant, seed, profile, update, name, value."""
        where, args = [], []
        if names is not None:
            names = list(names)
            where.append(f"m.name IN ({', '.join('?' * len(names))})")
            args += names
        if run_ids is not None:
            run_ids = list(run_ids)
            where.append(f"m.run_id IN ({', '.join('?' * len(run_ids))})")
            args += run_ids
        sql = f"""SELECT m.run_id, r.task, r.method, r.variant, r.seed, r.profile, m."update", m.name, m.value
                  FROM metrics m JOIN runs r ON r.id = m.run_id
                  {"WHERE " + " AND ".join(where) if where else ""}
                  ORDER BY m.run_id, m."update", m.name"""
        df = pd.read_sql_query(sql, self.db.conn, params=args)
        df["value"] = df["value"].astype(float)
        return df

    def episodes_df(self, deterministic: bool | None = None, latest_only: bool = False, expand_extras: bool = True):
        """Episodes joined with run_id, task, method, variant, seed, profile, status.

        ``latest_only``: for each run, only the episodes of its highest evaluated checkpoint.
        ``expand_extras``: task extras (``extras_json``) become columns (NaN where a task lacks them).
        """
        where = []
        if deterministic is not None:
            where.append(f"e.deterministic = {int(bool(deterministic))}")
        sql = f"""SELECT e.run_id, r.task, r.method, r.variant, r.seed, r.profile, r.status, e.checkpoint,
                  e.episode, e.outcome, e.success, e.completion_time, e.final_distance, e.max_tilt,
                  e.displacement, e.deterministic, e.extras_json
                  FROM episodes e JOIN runs r ON r.id = e.run_id
                  {"WHERE " + " AND ".join(where) if where else ""}
                  ORDER BY e.run_id, e.checkpoint, e.deterministic, e.episode"""
        df = pd.read_sql_query(sql, self.db.conn)
        if latest_only:
            df = df[latest_checkpoint_rows(df)].reset_index(drop=True)
        for col in ("completion_time", "final_distance", "max_tilt", "displacement"):
            df[col] = df[col].astype(float)  # NULL (NaN at write) -> NaN, never an object column of None
        if expand_extras and len(df):
            extras = pd.DataFrame([json.loads(x) for x in df["extras_json"]], index=df.index)
            for col in extras.columns:
                if col not in df.columns:
                    try:
                        df[col] = pd.to_numeric(extras[col])
                    except (TypeError, ValueError):
                        df[col] = extras[col]
        return df

