"""The live display of a sweep, read from the store (so it works for every executor).

One row per active run (updates done/total, samples/s, ETA, current training success) and one
overall row (updates over all runs). Finished runs leave the live area and print one line each.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from cgx.store import Store


def _fmt_eta(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "--:--"
    seconds = int(seconds)
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class SweepProgress:
    """``with SweepProgress(db, runs) as p: execute(..., poll=p.poll)``."""

    def __init__(self, db_path: str | Path, runs: list[dict], console: Console | None = None):
        self.db_path = str(db_path)
        self.runs = {int(r["run_id"]): r for r in runs}  # run_id -> {"key", "total_updates", ...}
        self.console = console or Console(file=sys.stdout)  # our own handle: training redirects sys.stdout
        self.progress = Progress(
            TextColumn("{task.description}"), BarColumn(bar_width=24), MofNCompleteColumn(),
            TextColumn("{task.fields[info]}"), TimeElapsedColumn(),
            console=self.console, redirect_stdout=False, redirect_stderr=False, transient=False,
        )
        total = self.total = sum(int(r["total_updates"]) for r in runs)
        self.overall = self.progress.add_task("[bold]all runs", total=total, info=f"{len(runs)} runs")
        self.tasks: dict[int, int] = {}
        self.reported: set[int] = set()
        self._store: Store | None = None
        self._first: tuple[float, int] | None = None  # (time, updates done) at the first progress seen
        # A run that failed before this sweep and is being retried still reads 'failed' until its
        # worker marks it running; that old failure is not news, so it is neither printed nor counted.
        with Store(self.db_path) as store:
            self._stale = {int(r["id"]): (r["finished_at"], r["error"])
                           for r in store.select_runs(ids=list(self.runs), status=["failed"])}

    def __enter__(self) -> "SweepProgress":
        self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.poll()
        finally:
            self.progress.stop()
            if self._store is not None:
                self._store.close()

    def poll(self) -> None:
        if self._store is None:
            self._store = Store(self.db_path)
        rows = {r["id"]: r for r in self._store.select_runs(ids=list(self.runs))}
        succ = self._store.latest_metric(rows, "success_rate")
        done_total = 0
        finished = 0
        for run_id, info in self.runs.items():
            row = rows.get(run_id)
            if row is None:
                continue
            total = int(row["total_updates"] or info["total_updates"])
            updates = int(row["updates"] or 0)
            status = row["status"]
            if status == "failed" and self._stale.get(run_id) == (row["finished_at"], row["error"]):
                status = "pending"
            else:
                self._stale.pop(run_id, None)
            done_total += total if status == "finished" else updates
            finished += status in ("finished", "failed")
            if status in ("finished", "failed"):
                if run_id in self.tasks:
                    self.progress.update(self.tasks[run_id], completed=updates, visible=False)
                if run_id not in self.reported and info.get("report", True):
                    self.reported.add(run_id)
                    mark = "[green]finished[/]" if status == "finished" else f"[red]failed[/]: {escape(str(row['error']))}"
                    self.progress.console.print(f"{info['key']}: {mark}", highlight=False, soft_wrap=True)
                continue
            if status != "running" and updates == 0:
                continue
            sps = row["samples_per_s"]
            per_update = (row["samples"] / updates) if updates else None
            eta = (total - updates) * per_update / sps if sps and per_update else None
            s = succ.get(run_id)
            fields = (f"{sps:,.0f} samples/s" if sps else "- samples/s") + f"  ETA {_fmt_eta(eta)}" + \
                     (f"  success {s:.0%}" if s is not None else "")
            if run_id not in self.tasks:
                self.tasks[run_id] = self.progress.add_task(info["key"], total=total, info=fields)
            self.progress.update(self.tasks[run_id], completed=updates, total=total, info=fields)
        now = time.monotonic()
        if self._first is None and done_total > 0:
            self._first = (now, done_total)
        eta = None
        if self._first is not None and done_total > self._first[1]:
            rate = (done_total - self._first[1]) / (now - self._first[0])
            eta = (self.total - done_total) / rate
        self.progress.update(self.overall, completed=done_total,
                             info=f"{finished}/{len(self.runs)} runs done  ETA {_fmt_eta(eta)}")
