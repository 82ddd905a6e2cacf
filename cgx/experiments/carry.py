"""Carry unfinished runs to another machine inside a store export, so ``cgx run`` resumes them there.

Why: the store and the run folders are build outputs, lost with their machine, and a CSV export
(``cgx db export --csv``) carries finished runs only: an interrupted run would start over on a new
machine. A chair run at the ``cpu`` profile takes longer than some machines are held, so a sweep
must be able to stop on one machine and go on on the next. ``cgx db export --carry`` therefore adds
``<DIR>/checkpoints/<run id>/model_<updates>.pt``, the newest checkpoint of every run that is not
finished (it holds the weights, the optimiser, the RNG states and the episodes in progress: a
resumed run gives the numbers an uninterrupted one gives), and exports all of those runs' metrics
rows. ``cgx db import`` puts each file into the run folder that ``cgx run`` plans for that run under
this machine's ``paths.runs`` (or ``--runs-dir``). Only the newest checkpoint travels (2 MB for the ``cpu`` profile's
networks); a carried run cannot be re-evaluated at older checkpoints.
"""

from __future__ import annotations

import csv
import gzip
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from cgx.errors import CgxError
from cgx.experiments import checkpoints as ck
from cgx.experiments.store import Store

CARRY_DIR = "checkpoints"
_RUN_DIR = re.compile(r"^\d+$")


def _atomic_copy(src: Path, dst: Path, copied: list[Path]) -> None:
    """Copy through a temporary file and a rename; both paths go into ``copied`` first."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp")
    copied += [tmp, dst]
    shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


def unfinished_runs(store) -> list[dict]:
    """Runs whose training is not done (pending, running, interrupted, failed), by id."""
    return [r for r in store.select_runs() if r["status"] != "finished"]


def pick_checkpoints(store) -> tuple[dict[int, Path], list[int]]:
    """({run id: newest checkpoint that loads} of the unfinished runs, [ids of those still training]).

    Pick them before the metrics are exported: a run that trains on meanwhile then has metrics at
    least up to its carried checkpoint (the resume drops the rows past it), never a gap. Runs
    without a checkpoint (registered, never saved) or without a run folder are skipped: they start
    from update 0 anyway."""
    from cgx.experiments.train import is_locked

    wanted, live = {}, []
    for row in unfinished_runs(store):
        if not row["run_dir"]:
            continue
        latest = ck.load_latest(row["run_dir"])
        if latest is None:
            continue
        wanted[int(row["id"])] = ck.checkpoint_path(row["run_dir"], latest[0])
        if is_locked(row["run_dir"]):
            live.append(int(row["id"]))
    return wanted, live


def copy_checkpoints(wanted: dict[int, Path], out_dir: str | Path, unfinished: set[int]) -> list[Path]:
    """Copy each picked checkpoint to ``<out_dir>/checkpoints/<id>/`` (atomically) and tidy the folder.

    Removed: the carried files of runs that are no longer unfinished, and older checkpoints of runs
    carried now. Kept: the carried file of an unfinished run that has no checkpoint here (say, its
    run folder is elsewhere), as it may be the only copy."""
    root = Path(out_dir) / CARRY_DIR
    written = []
    for run_id, src in wanted.items():
        dst = root / str(run_id) / src.name
        _atomic_copy(src, dst, [])
        written.append(dst)
    if root.is_dir():
        for d in root.iterdir():
            if not (d.is_dir() and _RUN_DIR.match(d.name)):
                continue
            run_id = int(d.name)
            if run_id in unfinished and run_id not in wanted:
                continue
            keep = wanted.get(run_id)
            for f in d.iterdir():
                if f.is_file() and (keep is None or f.name != keep.name):
                    f.unlink()
            if keep is None and not any(d.iterdir()):
                d.rmdir()
    return written


@dataclass(frozen=True)
class Carried:
    run_id: int
    source: Path  # the exported checkpoint file
    run_dir: Path  # where it goes on this machine


def plan_import(in_dir: str | Path, runs_root: str | Path) -> list[Carried]:
    """Check the carried checkpoints of an export folder against its ``runs.csv`` before anything is
    written: each must name a run of the export that is not finished, carry that run's config hash,
    and go to a run folder that holds no checkpoint yet. Raises :class:`CgxError` naming the file."""
    import torch

    from cgx.experiments.identity import run_dir_for

    folder = Path(in_dir)
    root = folder / CARRY_DIR
    if not root.is_dir():
        return []
    runs_file = Store.export_file(folder, "runs")
    if runs_file is None:
        raise CgxError(f"{folder / 'runs.csv'}: no such file (give the folder `cgx db export --csv` wrote)")
    with (gzip.open if runs_file.suffix == ".gz" else open)(runs_file, "rt", newline="") as fh:
        rows = {int(r["id"]): r for r in csv.DictReader(fh)}
    plan = []
    for d in sorted((p for p in root.iterdir() if p.is_dir() and _RUN_DIR.match(p.name)), key=lambda p: int(p.name)):
        files = sorted(p for p in d.iterdir() if ck.CHECKPOINT_NAME.match(p.name))
        if len(files) != 1:
            raise CgxError(f"{d}: expected one model_<updates>.pt, found {len(files)}")
        src, run_id = files[0], int(d.name)
        row = rows.get(run_id)
        if row is None:
            raise CgxError(f"{src}: run {run_id} is in no {runs_file} row")
        if row["status"] == "finished":
            raise CgxError(f"{src}: run {run_id} is finished; only unfinished runs are carried")
        try:
            infos = torch.load(src, weights_only=False, map_location="cpu").get("infos", {})
        except Exception as err:  # noqa: BLE001 - a damaged or foreign file: say which
            raise CgxError(f"{src}: not a readable checkpoint ({type(err).__name__})") from None
        if infos.get("config_hash") != row["config_hash"]:
            raise CgxError(f"{src}: config hash {infos.get('config_hash')!r} is not run {run_id}'s "
                           f"{row['config_hash']!r}")
        run_dir = run_dir_for(Path(runs_root).resolve(), row["task"], row["method"], row["variant"] or "",
                              int(row["seed"]))
        if ck.list_checkpoints(run_dir):
            raise CgxError(f"{run_dir}: already holds checkpoints; not overwriting them with {src}")
        plan.append(Carried(run_id, src, run_dir))
    return plan


def restore_checkpoints(plan: list[Carried], store, copied: list[Path]) -> None:
    """Copy each planned checkpoint into its run folder and point the run's ``run_dir`` at it.
    Appends every file it writes to ``copied`` first, so a caller can remove them if the import
    fails (the caller holds the store's transaction)."""
    for c in plan:
        dst = ck.checkpoint_path(c.run_dir, int(ck.CHECKPOINT_NAME.match(c.source.name).group(1)))
        _atomic_copy(c.source, dst, copied)
        store.db["runs"].update(c.run_id, {"run_dir": str(c.run_dir)})
