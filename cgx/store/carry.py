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
from cgx.store.transfer import Transfer

CARRY_DIR = "checkpoints"
RUN_DIR = re.compile(r"^\d+$")


@dataclass(frozen=True)
class Carried:
    run_id: int
    source: Path  # the exported checkpoint file
    run_dir: Path  # the run folder it goes into on this machine
    dest: Path  # the file it becomes there


def atomic_copy(src: Path, dst: Path, copied: list[Path]) -> None:
    """Copy through a temporary file and a rename; both paths go into ``copied`` first."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp")
    copied += [tmp, dst]
    shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


def unfinished_runs(store) -> list[dict]:
    """Runs whose training is not done (pending, running, interrupted, failed), by id."""
    return [r for r in store.select_runs() if r["status"] != "finished"]


def copy_checkpoints(wanted: dict[int, Path], out_dir: str | Path, unfinished: set[int]) -> list[Path]:
    """Copy each picked checkpoint to ``<out_dir>/checkpoints/<id>/`` (atomically) and tidy the folder.

    Removed: the carried files of runs that are no longer unfinished, and older checkpoints of runs
    carried now. Kept: the carried file of an unfinished run that has no checkpoint here (say, its
    run folder is elsewhere), as it may be the only copy."""
    root = Path(out_dir) / CARRY_DIR
    written = []
    for run_id, src in wanted.items():
        dst = root / str(run_id) / src.name
        atomic_copy(src, dst, [])
        written.append(dst)
    if root.is_dir():
        for d in root.iterdir():
            if not (d.is_dir() and RUN_DIR.match(d.name)):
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


def carried_files(in_dir: str | Path) -> tuple[Path | None, dict[int, dict], list[tuple[int, list[Path]]]]:
    """The carried checkpoints of an export folder and the rows of its ``runs.csv``: (that file,
    {run id: its row}, [(run id, the files of its carried folder)] by id); no carried folder: (None, {}, [])."""
    folder = Path(in_dir)
    root = folder / CARRY_DIR
    if not root.is_dir():
        return None, {}, []
    runs_file = Transfer.export_file(folder, "runs")
    if runs_file is None:
        raise CgxError(f"{folder / 'runs.csv'}: no such file (give the folder `cgx db export --csv` wrote)")
    with (gzip.open if runs_file.suffix == ".gz" else open)(runs_file, "rt", newline="") as fh:
        rows = {int(r["id"]): r for r in csv.DictReader(fh)}
    dirs = sorted((p for p in root.iterdir() if p.is_dir() and RUN_DIR.match(p.name)), key=lambda p: int(p.name))
    return runs_file, rows, [(int(d.name), sorted(d.iterdir())) for d in dirs]


def restore_checkpoints(plan: list[Carried], store, copied: list[Path]) -> None:
    """Copy each planned checkpoint into its run folder and point the run's ``run_dir`` at it.
    Appends every file it writes to ``copied`` first, so a caller can remove them if the import
    fails (the caller holds the store's transaction)."""
    for c in plan:
        atomic_copy(c.source, c.dest, copied)
        store.set_run_fields(c.run_id, run_dir=str(c.run_dir))
