"""CSV export and import of a results store (the committed ``reports/export`` folder).

A mixin of :class:`cgx.store.Store`: the methods use its connection (``self.db``) and transaction.
"""

from __future__ import annotations

import csv
import gzip as gz
from pathlib import Path
from typing import Any

import pandas as pd

from cgx.errors import CgxError
from cgx.store.schema import EXPORT_OPTIONAL, EXPORT_TABLES, declared


class Transfer:
    EXPORT_TABLES = EXPORT_TABLES

    def export_csv(self, out_dir: str | Path, tables: list[str] | None = None,
                   metrics_filter: Any = None, gzip: list[str] | None = None) -> list[Path]:
        """Write the raw tables (default all: runs.csv, metrics.csv, episodes.csv) into ``out_dir``;
        ``metrics_filter`` (DataFrame -> DataFrame) picks the metrics rows written.

        A table named in ``gzip`` is written as ``<table>.csv.gz`` instead (about 6x smaller for
        metrics, the table that outgrows a commit), with the gzip header's time set to 0 so the same
        rows give the same bytes; the other form of a written table is removed, so the folder never
        holds both. A column of EXPORT_OPTIONAL that is NULL in every row is left out (``runs.outcomes``
        of cgx's own tasks), so a store without a task of your own exports what it did before."""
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
            df = df.drop(columns=[c for c in EXPORT_OPTIONAL.get(table, ()) if c in df.columns and df[c].isna().all()])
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
        neither, or an episode whose outcome is not in its run's outcome set (``runs.outcomes``), stops
        the import before anything is written.
        """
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
            opener = gz.open if path.suffix == ".gz" else open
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
            self._check_imported_outcomes(runs, tables.get("episodes", []), files)
            for table, rows in tables.items():
                if rows:
                    self.db[table].insert_all(rows, batch_size=2000)
        return {table: len(rows) for table, rows in tables.items()}

    def _check_imported_outcomes(self, runs: list[dict], episodes: list[dict], files: dict[str, Path]) -> None:
        """Each imported run's outcome set is a set of outcome names, and each imported episode ends
        in its run's (the run imported with it, or one already in the store)."""
        sets = {}
        for line, r in enumerate(runs, start=2):
            where = f"{files['runs']}, line {line}: outcomes of run {r['id']} ({r['task']})"
            sets[int(r["id"])] = (declared(r.get("outcomes"), where), r["task"])
        for line, e in enumerate(episodes, start=2):
            rid = int(e["run_id"])
            if rid not in sets:
                sets[rid] = (self.run_outcomes(rid), self.get_run(rid)["task"])
            allowed, task = sets[rid]
            if e["outcome"] not in allowed:
                raise CgxError(f"{files['episodes']}, line {line}: outcome {e['outcome']!r} of run {rid} ({task}) is "
                               f"not one its task declares ({', '.join(allowed)})")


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
