"""The trainer's side of carrying unfinished runs in a store export (the files: :mod:`cgx.store.carry`):
which checkpoint of each unfinished run travels, and where a carried one goes on this machine.
"""

from __future__ import annotations

from pathlib import Path

import torch

from cgx.errors import CgxError
from cgx.experiments import checkpoints as ck
from cgx.experiments.identity import run_dir_for
from cgx.experiments.lock import is_locked
from cgx.store.carry import CARRY_DIR, Carried, carried_files, unfinished_runs


def pick_checkpoints(store) -> tuple[dict[int, Path], list[int]]:
    """({run id: newest checkpoint that loads} of the unfinished runs, [ids of those still training]).

    Pick them before the metrics are exported: a run that trains on meanwhile then has metrics at
    least up to its carried checkpoint (the resume drops the rows past it), never a gap. Runs
    without a checkpoint (registered, never saved) or without a run folder are skipped: they start
    from update 0 anyway."""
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


def plan_import(in_dir: str | Path, runs_root: str | Path) -> list[Carried]:
    """Check the carried checkpoints of an export folder against its ``runs.csv`` before anything is
    written: each must name a run of the export that is not finished, carry that run's config hash,
    and go to a run folder that holds no checkpoint yet. Raises :class:`CgxError` naming the file."""
    runs_file, rows, carried = carried_files(in_dir)
    plan = []
    for run_id, found in carried:
        files = [p for p in found if ck.CHECKPOINT_NAME.match(p.name)]
        if len(files) != 1:
            raise CgxError(f"{Path(in_dir) / CARRY_DIR / str(run_id)}: expected one model_<updates>.pt, found {len(files)}")
        src = files[0]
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
        dest = ck.checkpoint_path(run_dir, int(ck.CHECKPOINT_NAME.match(src.name).group(1)))
        plan.append(Carried(run_id, src, run_dir, dest))
    return plan
