"""The issue's first done-when check on the real MuJoCo task: `cgx run --task box_push --method mc+ws
--seeds 2 --profile smoke` writes 2 finished runs and their episodes, each outcome one of the five."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from cgx.store import Store
from cgx.contracts import OUTCOMES

pytest.importorskip("mujoco")
pytest.importorskip("cgx.sim.tasks.box_push")
pytest.importorskip("cgx.assets.library")

ROOT = Path(__file__).resolve().parents[2]


def test_box_push_smoke_sweep_writes_finished_runs_and_valid_outcomes(tmp_path):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cgx = [sys.executable, "-m", "cgx", "-c", str(ROOT / "experiments.yaml"),
           "--set", f"assets.out={tmp_path / 'assets'}"]
    built = subprocess.run(cgx + ["assets", "build", "--only", "boxes"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=300)
    assert built.returncode == 0, built.stderr
    res = subprocess.run(cgx + ["run", "--task", "box_push", "--method", "mc+ws", "--seeds", "2", "--profile", "smoke"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr + res.stdout
    with Store(tmp_path / "results.sqlite") as s:
        runs = s.runs_df()
        eps = s.episodes_df()
        metrics = s.metrics_df()
    assert len(runs) == 2 and set(runs["status"]) == {"finished"} and set(runs["task"]) == {"box_push"}
    smoke_episodes = 4
    # experiments.yaml's evaluation.also_stochastic: each run is evaluated with the mean action and sampling
    assert eps.groupby(["run_id", "deterministic"]).size().tolist() == [smoke_episodes] * 4
    assert set(eps["outcome"]) <= set(OUTCOMES)
    assert ((eps["success"] == 1) == (eps["outcome"] == "success")).all()
    assert {"reward/task", "reward/exploration", "reward/regularisation", "weight/exploration"} <= set(metrics["name"])


def test_run_builds_missing_assets_first(tmp_path):
    """A fresh checkout has no assets/: `cgx run` builds the sets its tasks need before training."""
    env = dict(os.environ, OMP_NUM_THREADS="1")
    assets = tmp_path / "fresh-assets"
    cgx = [sys.executable, "-m", "cgx", "-c", str(ROOT / "experiments.yaml"),
           "--set", f"assets.out={assets}", "--set", "assets.sets.boxes.count=2"]
    res = subprocess.run(cgx + ["run", "--task", "box_push", "--method", "mc+ws", "--seeds", "1", "--profile", "smoke",
                                "--no-eval"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr + res.stdout
    assert "assets: built boxes" in res.stdout
    assert (assets / "boxes" / "manifest.json").exists()
    assert not (assets / "chairs-procedural").exists()  # only what the task needs
    with Store(tmp_path / "results.sqlite") as s:
        assert s.runs_df()["status"].tolist() == ["finished"]
