"""Read the results store (SQLite) into pandas for the reports.

A report opens the store read-only (``Store(path, readonly=True)``): it can then run anywhere the
``.sqlite`` file is, and never writes to it.

Which rows a report uses is one :class:`Selection`: tasks, methods, ablation variants, the
profile, deterministic or stochastic evaluation and the checkpoint. Two rules keep the numbers
honest:

- one run per (task, method, variant, profile, seed): if a seed was trained more than once (a
  changed config gives a new config hash), the newest run with evaluation episodes counts;
- one checkpoint per run: the last evaluated one unless ``checkpoint`` names another.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass

import numpy as np
import pandas as pd

from cgx.contracts import METHODS, OUTCOMES, TASKS
from cgx.errors import CgxError
from cgx.store.schema import declared

RUN_COLUMNS = ["run_id", "task", "method", "variant", "seed", "profile", "status", "updates",
               "total_updates", "samples", "config_hash"]
GROUP = ["task", "method", "variant"]


@dataclass(frozen=True)
class Selection:
    """Which runs and episodes a report uses. Empty tuples mean "all"."""

    tasks: tuple[str, ...] = ()
    methods: tuple[str, ...] = ()
    # None: every variant; "" (or "none") is the base method; "METHOD=VARIANT" picks that method's
    # variant alone (e.g. a scalar-critic baseline from the setting whose runs it shares)
    variants: tuple[str, ...] | None = None
    profile: str | None = None  # None: the only profile in the store (an error if several)
    deterministic: bool = True
    checkpoint: int | None = None  # None: each run's last evaluated checkpoint

    def describe_filters(self) -> str:
        parts = [f"--task {t}" for t in self.tasks] + [f"--method {m}" for m in self.methods]
        parts += [f"--variant {v or 'none'}" for v in (self.variants or ())]
        if self.profile:
            parts.append(f"--profile {self.profile}")
        return " ".join(parts)


class Reader:
    """The reads the reports make, through a :class:`Selection`; a mixin of :class:`cgx.store.Store`
    (``self.conn``, ``self.path``, ``self.tables``)."""

    def _query(self, sql: str, params: tuple = ()) -> pd.DataFrame:
        try:
            return pd.read_sql_query(sql, self.conn, params=params)
        except (sqlite3.DatabaseError, pd.errors.DatabaseError) as err:
            raise CgxError(f"{self.path}: cannot read the store ({err})") from None

    # -- runs ------------------------------------------------------------------------------

    def all_runs(self) -> pd.DataFrame:
        df = self._query("SELECT * FROM runs")
        df = df.rename(columns={"id": "run_id"})
        for col in RUN_COLUMNS:
            if col not in df.columns:
                df[col] = np.nan
        df["variant"] = df["variant"].fillna("").astype(str)
        df["profile"] = df["profile"].fillna("").astype(str)
        return df

    def runs(self, sel: Selection, need: str = "episodes") -> pd.DataFrame:
        """The runs the selection names, one per seed, with the resolved profile.

        ``need`` is the table a run must have rows in to count ("episodes", "metrics" or None).
        Raises CgxError with a one-line message when nothing matches.
        """
        df = self.all_runs()
        if df.empty:
            raise CgxError(f"{self.path}: the store holds no runs yet (train and evaluate with `cgx run` first)")
        df = df[df["status"].fillna("") != "failed"]
        avail = _available(df)
        if sel.tasks:
            df = df[df["task"].isin(sel.tasks)]
        if sel.methods:
            df = df[df["method"].isin(sel.methods)]
        if sel.variants is not None:
            df = df[variant_mask(df, sel.variants)]
        if need and need in self.tables and not df.empty:
            if need == "episodes":
                have = self._query(
                    "SELECT DISTINCT run_id FROM episodes WHERE deterministic = ?", (int(sel.deterministic),))
            else:
                have = self._query(f"SELECT DISTINCT run_id FROM {need}")
            df = df[df["run_id"].isin(have["run_id"])]
        elif need and need not in self.tables:
            df = df.iloc[0:0]
        if df.empty:
            what = {"episodes": (" with " + ("deterministic" if sel.deterministic else "stochastic")
                                 + " evaluation episodes"),
                    "metrics": " with training metrics"}.get(need or "", "")
            filt = sel.describe_filters()
            raise CgxError(f"{self.path}: no runs{what} match{(' ' + filt) if filt else ''} (store has {avail})")
        profiles = sorted(df["profile"].unique())
        if sel.profile is not None:
            df = df[df["profile"] == sel.profile]
            if df.empty:
                raise CgxError(f"{self.path}: no matching runs of profile {sel.profile!r} (profiles here: {', '.join(profiles)})")
        elif len(profiles) > 1:
            raise CgxError(f"{self.path}: the matching runs mix profiles {', '.join(profiles)}; choose one with --profile")
        # One run per seed: the newest.
        df = df.sort_values("run_id").drop_duplicates(GROUP + ["profile", "seed"], keep="last")
        return df[RUN_COLUMNS].reset_index(drop=True)

    def declared_outcomes(self, run_ids) -> list[str]:
        """Every outcome the runs' tasks declare (``runs.outcomes``: cgx's OUTCOMES where NULL or in a
        store made before the column), each once, in the order of the runs and their sets."""
        ids = tuple(int(i) for i in run_ids)
        if not ids:
            return []
        if "outcomes" not in set(self._query("PRAGMA table_info(runs)")["name"]):
            return list(OUTCOMES)
        df = self._query(f"SELECT id, outcomes FROM runs WHERE id IN ({','.join('?' * len(ids))}) ORDER BY id", ids)
        return list(dict.fromkeys(o for rid, text in zip(df["id"], df["outcomes"])
                                  for o in declared(text, f"{self.path}: runs.outcomes of run {rid}")))

    # -- episodes --------------------------------------------------------------------------

    def episodes(self, sel: Selection) -> pd.DataFrame:
        """Evaluation episodes of the selected runs at one checkpoint each, with run columns."""
        runs = self.runs(sel, need="episodes")
        ids = tuple(int(i) for i in runs["run_id"])
        marks = ",".join("?" * len(ids))
        ep = self._query(
            f"SELECT * FROM episodes WHERE deterministic = ? AND run_id IN ({marks})",
            (int(sel.deterministic), *ids))
        if sel.checkpoint is not None:
            ep = ep[ep["checkpoint"] == sel.checkpoint]
            if ep.empty:
                raise CgxError(f"{self.path}: no evaluation episodes at checkpoint {sel.checkpoint} for the selected runs")
        else:
            ep = ep[latest_checkpoint_rows(ep)]
        ep = ep.merge(runs[["run_id", "task", "method", "variant", "seed", "profile"]], on="run_id")
        ep["completion_time"] = pd.to_numeric(ep["completion_time"], errors="coerce")
        ep["success"] = ep["success"].astype(bool)
        return ep.reset_index(drop=True)

    def episodes_of(self, run_ids, deterministic: bool) -> pd.DataFrame:
        """All evaluation episodes (every checkpoint) of these runs under one evaluation rule."""
        ids = tuple(int(i) for i in run_ids)
        if not ids:
            return self._query("SELECT * FROM episodes WHERE 0")
        return self._query(f"SELECT * FROM episodes WHERE deterministic = ? AND run_id IN ({','.join('?' * len(ids))})",
                           (int(deterministic), *ids))

    # -- metrics ---------------------------------------------------------------------------

    def metrics_of(self, run_ids, names: list[str]) -> pd.DataFrame:
        """The named training metrics (run_id, update, name, value) of these runs, by update."""
        ids = tuple(int(i) for i in run_ids)
        if not ids or not names or "metrics" not in self.tables:
            return pd.DataFrame(columns=["run_id", "update", "name", "value"])
        return self._query(f"SELECT run_id, \"update\", name, value FROM metrics WHERE run_id IN "
                           f"({','.join('?' * len(ids))}) AND name IN ({','.join('?' * len(names))}) "
                           f"ORDER BY run_id, \"update\"", (*ids, *names))

    def metrics(self, sel: Selection, names: list[str] | None = None, prefix: str | None = None) -> pd.DataFrame:
        """Training metrics of the selected runs (long format), with run columns."""
        runs = self.runs(sel, need="metrics")
        ids = tuple(int(i) for i in runs["run_id"])
        sql = f"SELECT run_id, \"update\", name, value FROM metrics WHERE run_id IN ({','.join('?' * len(ids))})"
        params: tuple = ids
        if names:
            sql += f" AND name IN ({','.join('?' * len(names))})"
            params += tuple(names)
        if prefix:
            sql += " AND name LIKE ?"
            params += (prefix + "%",)
        m = self._query(sql, params)
        return m.merge(runs[["run_id", "task", "method", "variant", "seed", "profile", "total_updates"]], on="run_id")


def latest_checkpoint_rows(episodes: pd.DataFrame) -> pd.Series:
    """The store's one rule for "a run's latest checkpoint": the highest checkpoint evaluated for
    the run under the same evaluation rule (mean action or sampled). A boolean mask of the rows
    (columns run_id, checkpoint and, where several rules are mixed, deterministic) at it."""
    keys = ["run_id", "deterministic"] if "deterministic" in episodes.columns else ["run_id"]
    return episodes["checkpoint"] == episodes.groupby(keys)["checkpoint"].transform("max")


def split_variants(variants: tuple[str, ...]) -> tuple[set[str], dict[str, set[str]]]:
    """``--variant`` values as (variants for every method, {method: its own variants}).

    ``METHOD=VARIANT`` is a method's own choice when METHOD is a method name (a ``--set`` grid's
    variant names also hold "=", but start with a config key, never with a method)."""
    every: set[str] = set()
    own: dict[str, set[str]] = {}
    for v in variants:
        method, sep, rest = v.partition("=")
        if sep and method in METHODS:
            own.setdefault(method, set()).add("" if rest in ("", "none") else rest)
        else:
            every.add("" if v in ("", "none") else v)
    return every, own


def variant_mask(df: pd.DataFrame, variants: tuple[str, ...]) -> pd.Series:
    """Rows whose variant the selection names: a method given its own (``METHOD=VARIANT``) keeps
    those only; the other methods keep the variants named for everyone (all of them if none is)."""
    every, own = split_variants(variants)
    keep = [v in own[m] if m in own else (not every or v in every) for m, v in zip(df["method"], df["variant"])]
    return pd.Series(keep, index=df.index, dtype=bool)


def group_key(method: str, variant: str = "") -> tuple:
    """Sort key: the base methods in the paper's order, then unknown methods, then each variant's
    runs together (an ablation over several methods reads as one block, in the paper's order)."""
    idx = METHODS.index(method) if method in METHODS else len(METHODS)
    return (1 if variant else 0, variant, idx, method)


def task_key(task: str) -> tuple:
    return (TASKS.index(task) if task in TASKS else len(TASKS), task)


def _available(df: pd.DataFrame) -> str:
    if df.empty:
        return "no usable runs"
    tasks = sorted(df["task"].unique(), key=task_key)
    groups = sorted({(m, v) for m, v in zip(df["method"], df["variant"])}, key=lambda g: group_key(*g))
    return f"tasks: {', '.join(tasks)}; methods: {', '.join(m + (f' [{v}]' if v else '') for m, v in groups)}"


def extras_column(episodes: pd.DataFrame, key: str) -> pd.Series:
    """One numeric field of ``episodes.extras_json`` (NaN where absent)."""
    def get(text: object) -> float:
        if not isinstance(text, str) or not text:
            return np.nan
        try:
            value = json.loads(text).get(key)
        except (ValueError, AttributeError):
            return np.nan
        return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else np.nan

    col = episodes["extras_json"] if "extras_json" in episodes.columns else pd.Series([None] * len(episodes))
    return pd.Series([get(t) for t in col], index=episodes.index, dtype=float)


def groups_in_order(df: pd.DataFrame) -> list[tuple[str, str]]:
    """The (method, variant) groups present in ``df``, in the reports' order."""
    return sorted({(m, v) for m, v in zip(df["method"], df["variant"])}, key=lambda g: group_key(*g))


def tasks_in_order(df: pd.DataFrame) -> list[str]:
    return sorted(df["task"].unique(), key=task_key)


def describe(episodes: pd.DataFrame, deterministic: bool = True) -> str:
    """"profile cpu · 5 seeds · 100 episodes/seed · mean action": what a figure is made of."""
    if episodes.empty:
        return ""
    seeds = episodes.groupby(GROUP)["seed"].nunique()
    per_seed = episodes.groupby(GROUP + ["seed"]).size()
    profile = ", ".join(sorted(episodes["profile"].unique()))
    s = f"{seeds.min()}" if seeds.min() == seeds.max() else f"{seeds.min()}-{seeds.max()}"
    e = f"{per_seed.min()}" if per_seed.min() == per_seed.max() else f"{per_seed.min()}-{per_seed.max()}"
    mode = "mean action" if deterministic else "sampled actions"
    return f"profile {profile} · {s} seed{'s' if seeds.max() > 1 else ''} · {e} episodes/seed · {mode}"
