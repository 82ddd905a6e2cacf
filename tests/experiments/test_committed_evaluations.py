"""The committed results stay valid: re-evaluating a carried checkpoint gives the stored episodes.

Why: the config hash says a stored run would train the same way, but only running its policy again
shows that today's env, observations and evaluation still give the numbers in the store. Every
checkpoint that ``reports/export`` carries and that the export holds a mean-action evaluation of is
evaluated again, on the assets built afresh from the run's own generator config, and each episode's
outcome, distance, tilt and displacement must equal the stored row. Carried checkpoints come and go
with the sweeps (a run that finishes takes its file out of the export), so ``reports/export/witness/
<run id>/model_<updates>.pt`` keeps, on purpose, one evaluated checkpoint of finished runs: a box
run of the headline and a dishwasher run (the articulated door). A witness holds what evaluation
loads (the actor, the critic, the multi-critic heads, ``infos``), not the optimiser and env state a
resume needs: 0.45 MB, not 2.2. ``cgx db import`` does not read that folder. Slow (assets build and
one evaluation per checkpoint, a few minutes): ``pytest -m slow``;
that each witness belongs to its run and has its evaluation is checked in the default suite.
"""

from __future__ import annotations

import copy
import csv
import gzip
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXPORT = ROOT / "reports" / "export"
WITNESS = "witness"
COLUMNS = ("episode", "outcome", "success", "final_distance", "max_tilt", "displacement")


def _read(table: str) -> list[dict]:
    plain, packed = EXPORT / f"{table}.csv", EXPORT / f"{table}.csv.gz"
    opener = (lambda: gzip.open(packed, "rt", newline="")) if packed.exists() else (lambda: plain.open(newline=""))
    with opener() as f:
        return list(csv.DictReader(f))


def _carried_with_evaluations() -> list[tuple[int, int]]:
    """(run id, checkpoint) of every carried checkpoint the export has mean-action episodes of."""
    evaluated = {(int(r["run_id"]), int(r["checkpoint"])) for r in _read("episodes") if r["deterministic"] == "1"}
    out = []
    for folder in sorted((EXPORT / "checkpoints").glob("*")):
        for f in folder.glob("model_*.pt"):
            key = (int(folder.name), int(f.stem.split("_")[1]))
            if key in evaluated:
                out.append(key)
    return out


def _witnesses() -> list[tuple[int, int]]:
    """(run id, checkpoint) of every witness file."""
    return sorted((int(f.parent.name), int(f.stem.split("_")[1])) for f in (EXPORT / WITNESS).glob("*/model_*.pt"))


def _checkpoint_file(run_id: int, checkpoint: int) -> Path:
    for folder in ("checkpoints", WITNESS):
        f = EXPORT / folder / str(run_id) / f"model_{checkpoint}.pt"
        if f.exists():
            return f
    raise FileNotFoundError(f"no checkpoint {checkpoint} of run {run_id} under {EXPORT}")


def test_each_witness_is_an_evaluated_checkpoint_of_its_finished_run():
    import torch

    runs = {int(r["id"]): r for r in _read("runs")}
    evaluated = {(int(r["run_id"]), int(r["checkpoint"])) for r in _read("episodes") if r["deterministic"] == "1"}
    witnesses = _witnesses()
    assert {task for task in (runs[i]["task"] for i, _ in witnesses if i in runs)} >= {"box_push", "dishwasher_open"}
    for run_id, checkpoint in witnesses:
        assert run_id in runs and runs[run_id]["status"] == "finished", run_id
        assert (run_id, checkpoint) in evaluated, (run_id, checkpoint)
        infos = torch.load(_checkpoint_file(run_id, checkpoint), weights_only=False, map_location="cpu")["infos"]
        assert infos["config_hash"] == runs[run_id]["config_hash"], run_id


def _same(a: str, b: str) -> bool:
    if a == b:
        return True
    try:
        return float(a) == float(b)
    except ValueError:
        return False


@pytest.mark.slow
@pytest.mark.parametrize("run_id, checkpoint", sorted(set(_carried_with_evaluations() + _witnesses())) or [pytest.param(0, 0, marks=pytest.mark.skip(
    reason="reports/export carries no checkpoint with a stored evaluation"))])
def test_a_carried_checkpoint_evaluates_to_its_stored_episodes(tmp_path, run_id, checkpoint):
    from cgx.assets.library import build_sets
    from cgx.config import from_raw
    from cgx.experiments.evaluate import evaluate_run
    from cgx.store import Store

    db = tmp_path / "results.sqlite"
    with Store(db) as store:
        store.import_csv(EXPORT)
        run = dict(store.get_run(run_id))
        stored_cfg = json.loads(run["config_json"])
        cfg = from_raw(copy.deepcopy(stored_cfg["raw"]), stored_cfg.get("source", "<store>"))
        cfg.assets.out = str(tmp_path / "assets")
        sets = list(cfg.tasks[run["task"]].sets)
        build_sets(cfg.assets, Path(cfg.assets.out), only=sets, jobs=1, progress=False)
        run_dir = tmp_path / "run"
        (run_dir / "checkpoints").mkdir(parents=True)
        src = _checkpoint_file(run_id, checkpoint)
        (run_dir / "checkpoints" / src.name).write_bytes(src.read_bytes())
        run["run_dir"] = str(run_dir)
        want = [r for r in _read("episodes") if int(r["run_id"]) == run_id and int(r["checkpoint"]) == checkpoint
                and r["deterministic"] == "1"]
        evaluate_run(store, run, checkpoint=checkpoint, episodes=len(want), deterministic=True, config=cfg)
        got = store.episodes_df(deterministic=True, expand_extras=False)
    got = got[(got["run_id"] == run_id) & (got["checkpoint"] == checkpoint)].sort_values("episode")
    assert len(got) == len(want)
    want = sorted(want, key=lambda r: int(r["episode"]))
    diff = [(w["episode"], c, w[c], g[c]) for w, (_, g) in zip(want, got.astype(str).iterrows()) for c in COLUMNS
            if not _same(w[c], g[c])]
    assert not diff, f"run {run_id}, checkpoint {checkpoint}: episodes that changed (episode, column, stored, now): {diff[:10]}"
