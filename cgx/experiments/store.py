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

Schema (the contract in notes/interfaces.md; extra columns ``error``, ``resumes``, ``resumed_from``
and ``versions`` (JSON: the Python, mujoco, torch, rsl-rl-lib and numpy a run last trained with) are
extensions; a store made before ``versions`` existed gains the column when opened):

- ``runs``: id, task, method, variant ('' for none), seed, profile, config_json, config_hash,
  git_commit, git_dirty, status (pending|running|finished|failed), started_at, finished_at,
  updates, total_updates, samples, samples_per_s, train_seconds, run_dir; UNIQUE(config_hash, seed).
- ``metrics``: run_id, update, name, value; PK(run_id, update, name).
- ``episodes``: run_id, checkpoint, episode, outcome, success, completion_time, final_distance,
  max_tilt, displacement, deterministic, extras_json; PK(run_id, checkpoint, episode, deterministic).
"""

from __future__ import annotations

import contextlib
import json
import math
import sqlite3
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Iterator

import sqlite_utils

from cgx.contracts import OUTCOMES
from cgx.errors import CgxError

STATUSES = ("pending", "running", "finished", "failed")

_SCHEMA = [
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


def now() -> str:
    """UTC timestamp in ISO 8601, second resolution (sorts as text)."""
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _real(x: Any) -> float | None:
    """A float for SQLite, None for NaN/inf (SQLite has no NaN; NULL reads back as NaN in pandas)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


class Store:
    """The results store at ``path`` (created with its schema on first open).

    Writes: :meth:`register_run`, :meth:`start_run`, :meth:`record_update`, :meth:`truncate_metrics`,
    :meth:`write_episodes`, :meth:`finish_run`, :meth:`fail_run`, :meth:`reset_run`.
    Reads: :meth:`get_run`, :meth:`find_run`, :meth:`select_runs`, :meth:`runs_df`,
    :meth:`metrics_df`, :meth:`episodes_df`, :meth:`export_csv`; :meth:`import_csv` reads an export back.
    """

    def __init__(self, path: str | Path, timeout: float = 120.0):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        conn = sqlite3.connect(str(self.path), timeout=timeout, check_same_thread=False)
        self.db = sqlite_utils.Database(conn)
        self._retry(lambda: self.db.execute("PRAGMA journal_mode=WAL").fetchall())
        self.db.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
        self.db.execute("PRAGMA synchronous=NORMAL")  # safe with WAL: a crash loses no committed tx
        with self.write():
            for stmt in _SCHEMA:
                self.db.execute(stmt)
            if "versions" not in {c[1] for c in self.db.execute("PRAGMA table_info(runs)").fetchall()}:
                self.db.execute("ALTER TABLE runs ADD COLUMN versions TEXT")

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

    def write_episodes(self, run_id: int, checkpoint: int, deterministic: bool, episodes: Iterable[dict]) -> int:
        """Replace the evaluation of (run, checkpoint, deterministic) with ``episodes`` (atomically).

        Each episode dict holds ``episode`` (index), the columns in EPISODE_COLUMNS (``outcome`` as a
        name in cgx.contracts.OUTCOMES) and any task extras, which go to ``extras_json``.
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
            self.db.execute("DELETE FROM episodes WHERE run_id = ? AND checkpoint = ? AND deterministic = ?",
                            [run_id, int(checkpoint), int(bool(deterministic))])
            if rows:
                self.db["episodes"].insert_all(rows)
        return len(rows)

    def finish_run(self, run_id: int) -> None:
        with self.write():
            self.db["runs"].update(run_id, {"status": "finished", "finished_at": now(), "error": None})

    def fail_run(self, run_id: int, error: str) -> None:
        with self.write():
            self.db["runs"].update(run_id, {"status": "failed", "finished_at": now(), "error": error[:2000]})

    # ------------------------------------------------------------------ queries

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
        import pandas as pd

        cols = ", ".join(f"r.{k}" for k in RUN_KEYS) + (", r.config_json" if with_config else "")
        sql = f"""SELECT {cols}, (SELECT m.value FROM metrics m WHERE m.run_id = r.id AND m.name = 'success_rate'
                  ORDER BY m."update" DESC LIMIT 1) AS train_success FROM runs r ORDER BY r.id"""
        df = pd.read_sql_query(sql, self.db.conn)
        for col in ("samples_per_s", "train_seconds", "train_success"):
            df[col] = df[col].astype(float)
        return df

    def metrics_df(self, names: Iterable[str] | None = None, run_ids: Iterable[int] | None = None):
        """Long table: run_id, task, method, variant, seed, profile, update, name, value."""
        import pandas as pd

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
        import pandas as pd

        where = []
        if deterministic is not None:
            where.append(f"e.deterministic = {int(bool(deterministic))}")
        if latest_only:
            where.append("e.checkpoint = (SELECT MAX(e2.checkpoint) FROM episodes e2 WHERE e2.run_id = e.run_id"
                         " AND e2.deterministic = e.deterministic)")
        sql = f"""SELECT e.run_id, r.task, r.method, r.variant, r.seed, r.profile, r.status, e.checkpoint,
                  e.episode, e.outcome, e.success, e.completion_time, e.final_distance, e.max_tilt,
                  e.displacement, e.deterministic, e.extras_json
                  FROM episodes e JOIN runs r ON r.id = e.run_id
                  {"WHERE " + " AND ".join(where) if where else ""}
                  ORDER BY e.run_id, e.checkpoint, e.deterministic, e.episode"""
        df = pd.read_sql_query(sql, self.db.conn)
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

    EXPORT_TABLES = {"runs": "id", "metrics": 'run_id, "update", name',
                     "episodes": "run_id, checkpoint, deterministic, episode"}

    def export_csv(self, out_dir: str | Path, tables: list[str] | None = None,
                   metrics_filter: Any = None, gzip: list[str] | None = None) -> list[Path]:
        """Write the raw tables (default all: runs.csv, metrics.csv, episodes.csv) into ``out_dir``;
        ``metrics_filter`` (DataFrame -> DataFrame) picks the metrics rows written.

        A table named in ``gzip`` is written as ``<table>.csv.gz`` instead (about 6x smaller for
        metrics, the table that outgrows a commit), with the gzip header's time set to 0 so the same
        rows give the same bytes; the other form of a written table is removed, so the folder never
        holds both."""
        import pandas as pd

        tables = list(tables or self.EXPORT_TABLES)
        gzip = list(gzip or [])
        for flag, names in (("--table", tables), ("--gzip", gzip)):
            unknown = [t for t in names if t not in self.EXPORT_TABLES]
            if unknown:
                raise CgxError(f"{flag} {unknown[0]!r}: no such table (known: {', '.join(self.EXPORT_TABLES)})")
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for table in tables:
            order = self.EXPORT_TABLES[table]
            df = pd.read_sql_query(f"SELECT * FROM {table} ORDER BY {order}", self.db.conn)
            if table == "metrics" and metrics_filter is not None:
                df = metrics_filter(df)
            packed = table in gzip
            path = out / (f"{table}.csv.gz" if packed else f"{table}.csv")
            tmp = path.with_name(path.name + ".tmp")
            df.to_csv(tmp, index=False, compression={"method": "gzip", "mtime": 0} if packed else None)
            tmp.replace(path)
            (out / (f"{table}.csv" if packed else f"{table}.csv.gz")).unlink(missing_ok=True)
            paths.append(path)
        return paths

    @staticmethod
    def export_file(folder: str | Path, table: str) -> Path | None:
        """The file of ``table`` in an export folder: ``<table>.csv`` or ``<table>.csv.gz``
        (None if neither); both there is an error, since either could be the stale one."""
        plain, packed = Path(folder) / f"{table}.csv", Path(folder) / f"{table}.csv.gz"
        if plain.is_file() and packed.is_file():
            raise CgxError(f"{plain} and {packed.name}: both are there; keep one (a later `cgx db export` "
                           "writes one and removes the other)")
        return plain if plain.is_file() else packed if packed.is_file() else None

    def import_csv(self, in_dir: str | Path) -> dict[str, int]:
        """Load an :meth:`export_csv` folder into this store; returns the rows added per table.

        Why: the store is a build output (gitignored, lost with its machine), while an export is small
        enough to commit. Importing it into a fresh store gives back every run, episode and metric it
        holds, ids included, so reports regenerate and ``cgx run`` skips the finished runs (their
        config hashes are in the rows). ``runs.csv`` is required, ``metrics.csv`` and ``episodes.csv``
        are read when present; any of them may be gzipped (``<table>.csv.gz``). All or nothing: a run
        whose id or (config_hash, seed) is already in the store, or a row naming a run that is in
        neither, stops the import before anything is written.
        """
        import csv
        import gzip

        folder = Path(in_dir)
        if self.export_file(folder, "runs") is None:
            raise CgxError(f"{folder / 'runs.csv'}: no such file (give the folder `cgx db export --csv` wrote)")
        tables: dict[str, list[dict]] = {}
        files: dict[str, Path] = {}
        for table in self.EXPORT_TABLES:
            path = self.export_file(folder, table)
            if path is None:
                continue
            files[table] = path
            info = {c[1]: c for c in self.db.execute(f"PRAGMA table_info({table})").fetchall()}
            opener = gzip.open if path.suffix == ".gz" else open
            try:
                with opener(path, "rt", newline="") as fh:
                    reader = csv.DictReader(fh)
                    header = reader.fieldnames or []
                    unknown = [h for h in header if h not in info]
                    if unknown:
                        raise CgxError(f"{path}: unknown column {unknown[0]!r} for table {table}")
                    missing = [c for c, (_, _, _, notnull, default, pk) in info.items()
                               if (notnull or pk) and default is None and c not in header]
                    if missing:
                        raise CgxError(f"{path}: missing column {missing[0]!r}")
                    rows = []
                    for line, raw in enumerate(reader, start=2):
                        try:
                            rows.append({k: _cell(v, info[k]) for k, v in raw.items()})
                        except ValueError as err:
                            raise CgxError(f"{path}, line {line}: {err}") from None
            except (OSError, EOFError, UnicodeDecodeError) as err:  # a truncated or foreign .gz, a binary file
                raise CgxError(f"{path}: unreadable ({err})") from None
            tables[table] = rows
        runs = tables["runs"]
        ids = {int(r["id"]) for r in runs}
        with self.write():
            for r in runs:
                clash = list(self.db.execute("SELECT id FROM runs WHERE id = ? OR (config_hash = ? AND seed = ?)",
                                             [r["id"], r["config_hash"], r["seed"]]).fetchall())
                if clash:
                    raise CgxError(f"{files['runs']}: run {r['id']} ({r['task']} {r['method']} "
                                   f"{r['variant'] or '-'} seed {r['seed']}) clashes with run {clash[0][0]} "
                                   f"already in {self.path}; import into a fresh store (--db NEW.sqlite)")
            known = ids | {int(x[0]) for x in self.db.execute("SELECT id FROM runs").fetchall()}
            for table in ("metrics", "episodes"):
                stray = next((r["run_id"] for r in tables.get(table, []) if r["run_id"] not in known), None)
                if stray is not None:
                    raise CgxError(f"{files[table]}: run_id {stray} is in no {files['runs'].name} row")
            for table, rows in tables.items():
                if rows:
                    self.db[table].insert_all(rows, batch_size=2000)
        return {table: len(rows) for table, rows in tables.items()}


def _cell(text: str, column: tuple) -> Any:
    """One CSV cell as the value its column holds (``column``: a PRAGMA table_info row).

    An empty cell is NULL, except in a NOT NULL text column with a default ('' for ``variant``),
    where pandas wrote '' as an empty cell too.
    """
    _, name, kind, notnull, default, _ = column
    if text == "":
        if notnull and default is not None and kind.upper() == "TEXT":
            return default.strip("'")
        if notnull:
            raise ValueError(f"empty {name!r}")
        return None
    kind = kind.upper()
    try:
        if kind == "INTEGER":
            f = float(text)
            if not f.is_integer():
                raise ValueError
            return int(f)
        if kind == "REAL":
            return float(text)
    except ValueError:
        raise ValueError(f"{name!r} = {text!r} is not {kind.lower()}") from None
    return text
