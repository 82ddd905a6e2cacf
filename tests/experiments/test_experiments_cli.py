"""`cgx run / eval / status / db export` end to end on toy_push (torch only, seconds), and the
one-line validation errors that write nothing."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cgx.cli import app
from cgx.store import Store
from cgx.contracts import OUTCOMES

from experiments_helpers import ROOT, write_config


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    return tmp_path


def cgx(*args: str):
    return CliRunner().invoke(app, list(args))


def _episode_rows(db: Path) -> list[tuple]:
    with Store(db) as s:
        df = s.episodes_df(expand_extras=False)
    cols = ["seed", "checkpoint", "episode", "outcome", "success", "completion_time", "final_distance",
            "max_tilt", "displacement", "deterministic", "extras_json"]
    return [tuple(map(repr, r)) for r in df[cols].itertuples(index=False)]


def test_run_trains_evaluates_skips_and_forces(here):
    cfg = write_config(here)
    res = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "mc+ws", "--seeds", "2", "--profile", "smoke")
    assert res.exit_code == 0, res.output
    from cgx.experiments.executors import available_cores

    if available_cores() >= 2:  # no --jobs: the two 1-thread runs train side by side
        assert "2 runs to do: 2 at a time" in res.output
    with Store("results.sqlite") as s:
        runs = s.runs_df()
        eps = s.episodes_df()
        metrics = s.metrics_df()
    assert len(runs) == 2 and set(runs["status"]) == {"finished"} and set(runs["updates"]) == {4}
    assert set(runs["samples"]) == {4 * 16 * 8} and runs["git_commit"].notna().all()
    assert len(eps) == 2 * 4 and set(eps["outcome"]) <= set(OUTCOMES) and set(eps["checkpoint"]) == {4}
    assert sorted(metrics.query("name == 'weight/exploration'")["update"]) == [1, 1, 2, 2, 3, 3, 4, 4]
    assert {"success_rate", "reward/task", "weight/task", "samples"} <= set(metrics["name"])
    d = here / "runs/toy_push/mc+ws/seed0"
    assert (d / "config.yaml").exists() and sorted(p.name for p in (d / "checkpoints").iterdir()) == ["model_2.pt", "model_4.pt"]
    meta = json.loads((d / "run.json").read_text())
    assert meta["config_hash"] == runs["config_hash"][0] and "git_dirty" in meta
    assert any(p.name.startswith("events.out.tfevents") for p in (d / "tb").iterdir())

    again = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "mc+ws", "--seeds", "2", "--profile", "smoke")
    assert again.exit_code == 0 and again.output.count("skipped; --force re-runs it") == 2
    forced = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "mc+ws", "--seed-list", "1",
                 "--profile", "smoke", "--force", "--json")
    assert forced.exit_code == 0, forced.output
    with Store("results.sqlite") as s:
        runs2 = s.runs_df()
        assert len(runs2) == 2 and len(s.episodes_df()) == 8
    assert runs2["finished_at"][1] >= runs["finished_at"][1] and runs2["id"].tolist() == runs["id"].tolist()

    status = cgx("-c", str(cfg), "status", "--json")
    rows = json.loads(status.output)
    assert [r["status"] for r in rows] == ["finished", "finished"] and rows[0]["eval_episodes"] == 4
    assert rows[0]["eval_sampled_episodes"] == 0 and rows[0]["eval_sampled_success"] is None
    ls = cgx("-c", str(cfg), "ls")
    assert ls.exit_code == 0 and "2 runs, toy_push, profile smoke" in ls.output  # one task: in the title
    assert " task " not in ls.output and "finished" in ls.output
    assert ls.output.count("(4)") == 2 and "sampled" not in ls.output  # mean-action evaluations only
    # One run's progress: windows of --every updates, the window means of the logged metrics.
    prog = json.loads(cgx("-c", str(cfg), "status", "--run", str(rows[0]["id"]), "--every", "3", "--json").output)
    assert [p["updates"] for p in prog] == ["1-3", "4-4"]
    w = metrics.query(f"name == 'weight/exploration' and run_id == {rows[0]['id']}").sort_values("update")["value"]
    assert prog[0]["w_exp"] == pytest.approx(w.iloc[:3].mean()) and prog[1]["w_exp"] == pytest.approx(w.iloc[3])
    assert prog[0]["sps"] > 0
    table = cgx("-c", str(cfg), "status", "--run", str(rows[0]["id"]), "--every", "2")
    assert table.exit_code == 0 and "1-2" in table.output and "3-4" in table.output
    missing = cgx("-c", str(cfg), "status", "--run", "99")
    assert missing.exit_code == 2 and "no run with id 99" in missing.output
    ev = cgx("-c", str(cfg), "eval", "--seed", "0", "--episodes", "6", "--stochastic", "--json")
    assert ev.exit_code == 0, ev.output
    (out,) = json.loads(ev.output)
    assert out["episodes"] == 6 and out["deterministic"] is False and out["checkpoint"] == 4
    with Store("results.sqlite") as s:
        assert len(s.episodes_df(deterministic=False)) == 6 and len(s.episodes_df(deterministic=True)) == 8
    exp = cgx("-c", str(cfg), "db", "export", "--csv", "csv")
    assert exp.exit_code == 0 and {p.name for p in (here / "csv").iterdir()} == {"runs.csv", "metrics.csv", "episodes.csv"}
    imp = cgx("-c", str(cfg), "db", "import", "--csv", "csv", "--db", "copy.sqlite")
    assert imp.exit_code == 0 and "2 runs" in imp.output and "14 episodes" in imp.output, imp.output
    assert _episode_rows(here / "copy.sqlite") == _episode_rows(here / "results.sqlite")
    again = cgx("-c", str(cfg), "db", "import", "--csv", "csv", "--db", "copy.sqlite")
    assert again.exit_code == 2 and "clashes with run" in again.stderr
    rerun = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "mc+ws", "--seeds", "2", "--profile", "smoke",
                "--db", "copy.sqlite", "--no-eval")
    assert rerun.exit_code == 0 and rerun.output.count("skipped; --force re-runs it") == 2, rerun.output
    packed = cgx("-c", str(cfg), "db", "export", "--csv", "gz", "--gzip", "metrics")
    assert packed.exit_code == 0 and {p.name for p in (here / "gz").iterdir()} == {"runs.csv", "metrics.csv.gz",
                                                                                  "episodes.csv"}
    unpacked = cgx("-c", str(cfg), "db", "import", "--csv", "gz", "--db", "copy2.sqlite")
    assert unpacked.exit_code == 0 and "2 runs" in unpacked.output, unpacked.output
    with Store("copy2.sqlite") as a, Store("copy.sqlite") as b:
        assert a.metrics_df().equals(b.metrics_df())
    typo = cgx("-c", str(cfg), "db", "export", "--csv", "gz2", "--gzip", "metric")
    assert typo.exit_code == 2 and "--gzip 'metric': no such table" in typo.stderr and not (here / "gz2").exists()
    bad = cgx("-c", str(cfg), "db", "import", "--csv", "nowhere", "--db", "fresh.sqlite")
    assert bad.exit_code == 2 and "nowhere/runs.csv: no such file" in bad.stderr
    assert not (here / "fresh.sqlite").exists()


def test_same_seed_twice_gives_identical_episode_rows(here):
    cfg = write_config(here, eval_episodes=8)
    for name in ("a", "b"):
        res = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "ppo", "--seeds", "1", "--profile", "smoke",
                  "--runs-dir", f"runs-{name}", "--db", f"{name}.sqlite")
        assert res.exit_code == 0, res.output
    a, b = _episode_rows(here / "a.sqlite"), _episode_rows(here / "b.sqlite")
    assert len(a) == 8 and a == b
    res = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "ppo", "--seed-list", "1", "--profile", "smoke",
              "--runs-dir", "runs-c", "--db", "c.sqlite")
    assert res.exit_code == 0 and _episode_rows(here / "c.sqlite") != a  # another seed, other rows


def test_run_evaluates_both_ways_with_also_stochastic(here):
    cfg = write_config(here, also_stochastic=True, eval_episodes=5)
    res = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "ppo", "--seeds", "1", "--profile", "smoke")
    assert res.exit_code == 0, res.output
    with Store("results.sqlite") as s:
        eps = s.episodes_df()
    assert eps.groupby("deterministic").size().to_dict() == {0: 5, 1: 5}
    assert set(eps["checkpoint"]) == {4}
    # `cgx status` shows both evaluations: mean action (eval) and sampled actions (sampled)
    row = json.loads(cgx("-c", str(cfg), "status", "--json").output)[0]
    for det, key in ((1, "eval"), (0, "eval_sampled")):
        sel = eps[eps["deterministic"] == det]
        assert row[f"{key}_episodes"] == 5 and row[f"{key}_success"] == pytest.approx(sel["success"].mean())
    table = cgx("-c", str(cfg), "status")
    assert table.exit_code == 0 and "sampled" in table.output and table.output.count("(5)") == 2
    # an older checkpoint evaluated with sampled actions afterwards: the row still pairs the
    # mean-action evaluation with the sampled one of the same checkpoint
    res = cgx("-c", str(cfg), "eval", "--run", str(row["id"]), "--stochastic", "--checkpoint", "2", "--episodes", "3")
    assert res.exit_code == 0, res.output
    row = json.loads(cgx("-c", str(cfg), "status", "--json").output)[0]
    assert row["eval_checkpoint"] == row["eval_sampled_checkpoint"] == 4 and row["eval_sampled_episodes"] == 5


def test_grid_variants_run_into_their_own_folders(here):
    cfg = write_config(here, updates=2)
    res = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "mc+ws", "--seeds", "1", "--profile", "smoke",
              "--set", "method.algorithm.advantage_mix=normalised,raw", "--no-eval")
    assert res.exit_code == 0, res.output
    with Store("results.sqlite") as s:
        runs = s.runs_df(with_config=True)
        assert len(s.episodes_df()) == 0  # --no-eval
    assert sorted(runs["variant"]) == ["method.algorithm.advantage_mix=normalised", "method.algorithm.advantage_mix=raw"]
    mixes = sorted(json.loads(c)["train_cfg"]["algorithm"]["advantage_mix"] for c in runs["config_json"])
    assert mixes == ["normalised", "raw"]
    assert (here / "runs/toy_push/mc+ws/method.algorithm.advantage_mix=raw/seed0/checkpoints/model_2.pt").exists()
    # the same sweep without --no-eval evaluates the finished runs (no retraining)
    res = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "mc+ws", "--seeds", "1", "--profile", "smoke",
              "--set", "method.algorithm.advantage_mix=normalised,raw")
    assert res.exit_code == 0, res.output
    with Store("results.sqlite") as s:
        assert s.episodes_df().groupby("run_id").size().tolist() == [4, 4]
        assert s.runs_df()["resumes"].tolist() == [0, 0] and s.metrics_df()["update"].max() == 2


BAD = [
    ("malformed yaml", ["run", "--task", "toy_push"], "profiles: {smoke: [unclosed\n", "malformed YAML"),
    ("unknown method", ["run", "--task", "toy_push", "--method", "dqn"], None, "unknown method 'dqn'"),
    ("unknown task", ["run", "--task", "sofa_lift"], None, "unknown task 'sofa_lift'"),
    ("bad --set value", ["run", "--task", "toy_push", "--set", "profiles.smoke.updates=many"], None,
     "profiles.smoke.updates = 'many'"),
    ("bad --set form", ["run", "--task", "toy_push", "--set", "updates"], None, "expected KEY=VALUE"),
    ("bad global --set", ["--set", "profiles.smoke.num_envs=0", "run", "--task", "toy_push"], None, "at least 1"),
    ("unknown learner key", ["run", "--task", "toy_push", "--set", "method.algorithm.nope=1"], None, "nope"),
    ("unknown profile", ["run", "--task", "toy_push", "--profile", "huge"], None, "no such profile"),
    ("unknown ablation", ["run", "--task", "toy_push", "--ablation", "nope"], None, "unknown ablation 'nope'"),
    ("bad seed list", ["run", "--task", "toy_push", "--seed-list", "0,x"], None, "--seed-list"),
    ("unknown executor", ["run", "--task", "toy_push", "--executor", "k8s"], None, "--executor 'k8s'"),
]


@pytest.mark.parametrize("name, args, text, fragment", BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(here, name, args, text, fragment):
    cfg = write_config(here)
    if text is not None:
        cfg.write_text(text)
    before = sorted(os.listdir(here))
    globals_, rest = (args[:2], args[2:]) if args[0] == "--set" else ([], args)
    res = cgx("-c", str(cfg), *globals_, *rest, "--profile" if "--profile" not in rest else "--seeds",
              "smoke" if "--profile" not in rest else "1")
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and fragment in lines[0], res.stderr
    assert sorted(os.listdir(here)) == before  # no store, no runs/


def test_status_without_a_store_is_a_clear_error(here):
    cfg = write_config(here)
    res = cgx("-c", str(cfg), "status")
    assert res.exit_code == 2 and "no results store" in res.stderr and not (here / "results.sqlite").exists()


@pytest.mark.parametrize("command", [["run"], ["eval"], ["status"], ["ls"], ["db", "export"], ["db", "import"]])
def test_help_renders(command):
    res = cgx(*command, "--help")
    assert res.exit_code == 0 and "Usage" in res.output, res.output


def test_a_run_trained_on_a_gpu_evaluates_here_with_device_cpu(here, monkeypatch):
    """The device is not a run's identity: a run whose profile ran on cuda evaluates on a CPU with
    --device cpu; without it, a machine with no GPU gets a one-line error and no rows change."""
    import sqlite3

    import torch

    cfg = write_config(here, eval_episodes=4)
    res = cgx("-c", str(cfg), "run", "--task", "toy_push", "--method", "ppo", "--seeds", "1", "--profile", "smoke")
    assert res.exit_code == 0, res.output
    with sqlite3.connect("results.sqlite") as db:  # as if trained on a GPU
        (raw,) = db.execute("select config_json from runs").fetchone()
        stored = json.loads(raw)
        stored["raw"]["profiles"]["smoke"]["device"] = "cuda"
        db.execute("update runs set config_json = ?", (json.dumps(stored),))
    before = _episode_rows(here / "results.sqlite")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    res = cgx("-c", str(cfg), "eval", "--run", "1")
    assert res.exit_code == 2 and "run 1: profile smoke runs on 'cuda', and this machine has no CUDA device: " \
                                  "cgx eval --device cpu" in res.output
    assert _episode_rows(here / "results.sqlite") == before
    res = cgx("-c", str(cfg), "eval", "--run", "1", "--device", "cpu", "--episodes", "3")
    assert res.exit_code == 0, res.output
    assert len(_episode_rows(here / "results.sqlite")) == 3  # that checkpoint's evaluation replaced
