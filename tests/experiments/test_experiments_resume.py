"""Interruption and parallelism: kill -9 mid-sweep then re-run; 4 parallel runs; submitit's path."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from cgx.store import Store
from cgx.rl.methods import group_weights

from experiments_helpers import ROOT, write_config


def cgx_cmd(cfg: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "cgx", "-c", str(cfg), *args]


def _env():
    return dict(os.environ, OMP_NUM_THREADS="1")


def _updates(db: Path, seed: int) -> int:
    if not db.exists():
        return 0
    try:
        with Store(db) as s:
            rows = s.select_runs(seed=[seed])
    except Exception:  # noqa: BLE001 - the schema may not exist yet
        return 0
    return int(rows[0]["updates"]) if rows else 0


def registered_run(cfg: Path, root: Path, method: str, total: int):
    """A toy_push smoke run of ``method`` (seed 0) planned under ``root/runs`` and registered in
    ``root/results.sqlite``: the spec, with its run id."""
    from cgx.config import read_yaml
    from cgx.experiments.sweep import plan_runs
    from cgx.experiments.train import store_config

    (spec,) = plan_runs(read_yaml(cfg), str(cfg), tasks=["toy_push"], methods=[method], ablations=None, seeds=[0],
                        profile="smoke", grid=[], runs_root=str(root / "runs"))
    with Store(root / "results.sqlite") as s:
        spec.run_id, _ = s.register_run(task=spec.task, method=spec.method, variant=spec.variant, seed=0,
                                        profile=spec.profile, config=store_config(spec), config_hash=spec.config_hash,
                                        total_updates=total, run_dir=spec.run_dir)
    return spec


def test_sigkill_mid_sweep_then_rerun_finishes_every_run_exactly_once(tmp_path):
    total = 60
    cfg = write_config(tmp_path, updates=total, save_interval=5, num_envs=32)
    db = tmp_path / "results.sqlite"
    # --jobs 1: one run at a time, so the kill leaves seed 1 registered but never started
    cmd = cgx_cmd(cfg, "run", "--task", "toy_push", "--method", "mc+ws", "--seeds", "2", "--profile", "smoke",
                  "--jobs", "1")
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=_env(), start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while _updates(db, 0) < 12:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.time() < deadline, "the sweep did not reach update 12"
        time.sleep(0.01)
    from cgx.experiments.cli import status_rows

    with Store(db) as s:
        assert status_rows(s)[0]["shown_status"] == "running"  # its lock is held by a live process
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    with Store(db) as s:
        (killed,) = s.select_runs(seed=[0])
        assert killed["status"] == "running" and 12 <= killed["updates"] < total
        (waiting,) = s.select_runs(seed=[1])  # registered up front, never started
        assert waiting["status"] == "pending" and waiting["updates"] == 0
    with Store(db) as s:
        assert status_rows(s)[0]["shown_status"] == "interrupted"
    ckpts = sorted(int(p.stem.split("_")[1]) for p in (tmp_path / "runs/toy_push/mc+ws/seed0/checkpoints").glob("model_*.pt"))
    assert ckpts and ckpts[-1] <= killed["updates"]

    again = subprocess.run(cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    with Store(db) as s:
        runs = s.runs_df()
        metrics = s.metrics_df()
        eps = s.episodes_df()
    assert len(runs) == 2 and runs["status"].tolist() == ["finished", "finished"]
    assert runs["updates"].tolist() == [total, total]
    r0 = runs.iloc[0]
    assert r0["resumes"] == 1 and r0["resumed_from"] == ckpts[-1] > 0
    assert runs.iloc[1]["resumes"] == 0
    for run_id in runs["id"]:
        m = metrics[(metrics.run_id == run_id) & (metrics.name == "weight/exploration")]
        assert sorted(m["update"]) == list(range(1, total + 1))  # every update once, none twice
        # the schedule follows the algorithm's own counter, which the checkpoint carried over
        expected = [group_weights("mc+ws", u - 1, total)[1] for u in sorted(m["update"])]
        assert m.sort_values("update")["value"].tolist() == pytest.approx(expected, abs=1e-6)
    assert not metrics.duplicated(["run_id", "update", "name"]).any()
    assert len(eps) == 2 * 4 and not eps.duplicated(["run_id", "checkpoint", "episode", "deterministic"]).any()
    log = (tmp_path / "runs/toy_push/mc+ws/seed0/train.log").read_text()
    assert f"resume from update {ckpts[-1]}" in log


def test_sigterm_to_a_parallel_sweep_checkpoints_every_run_at_its_update_and_exits_143(tmp_path):
    """`kill PID` on `cgx run --jobs 2`: the parent's handler tells both pool workers, each run
    saves a checkpoint at the update it was on (off the save interval) and stops, resumable; the
    sweep exits 143 and says so. Without the handler SIGTERM kills the parent mid-update and the
    runs would have no checkpoint at all (the save interval is past the end), and the workers,
    orphaned, would go on training."""
    total = 5000
    cfg = write_config(tmp_path, updates=total, save_interval=10 * total, num_envs=16)
    db = tmp_path / "results.sqlite"
    cmd = cgx_cmd(cfg, "run", "--task", "toy_push", "--method", "mc", "--seeds", "2", "--profile", "smoke",
                  "--jobs", "2")
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=_env(), start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 180
        while _updates(db, 0) < 3 or _updates(db, 1) < 3:
            assert proc.poll() is None, proc.stderr.read()
            assert time.time() < deadline, "the runs did not reach update 3"
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)  # the parent only, as `kill PID` does
        out, err = proc.communicate(timeout=60)
    finally:  # without the handler the workers outlive their parent: never leave them training
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert proc.returncode == 143, err
    assert "SIGTERM: 2 stopped at a checkpoint, 0 not started" in out
    with Store(db) as s:
        runs = s.select_runs()
    for r in runs:
        assert r["status"] == "running" and 3 <= r["updates"] < total
        ckpts = [int(p.stem.split("_")[1]) for p in Path(r["run_dir"]).glob("checkpoints/model_*.pt")]
        assert ckpts == [r["updates"]]
        assert "stopped by SIGTERM after update" in (Path(r["run_dir"]) / "train.log").read_text()


def test_sigterm_in_a_one_at_a_time_sweep_leaves_the_next_run_unstarted_and_the_same_command_resumes(
        tmp_path, monkeypatch):
    """--jobs 1, in this process: the SIGTERM arrives after update 1 of seed 0, which stops there
    with a checkpoint; seed 1 is not started; the handler is restored afterwards; the same command
    then finishes both, seed 0 from its checkpoint."""
    from typer.testing import CliRunner

    import cgx.experiments.train as train_mod
    from cgx.cli import app
    from cgx.experiments import checkpoints as ck

    cfg = write_config(tmp_path, updates=4, save_interval=100, num_envs=16)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    before = signal.getsignal(signal.SIGTERM)
    log = train_mod._Recorder.log

    def log_then_sigterm(self, *args, **kwargs):
        log(self, *args, **kwargs)
        if kwargs.get("it", args[0] if args else None) == 0:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(train_mod._Recorder, "log", log_then_sigterm)
    args = ["-c", str(cfg), "run", "--task", "toy_push", "--method", "ppo", "--seeds", "2", "--profile", "smoke",
            "--jobs", "1"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 143, result.output
    assert "SIGTERM: 1 stopped at a checkpoint, 1 not started" in result.output
    assert signal.getsignal(signal.SIGTERM) is before
    with Store(tmp_path / "results.sqlite") as s:
        first, second = s.select_runs()
    assert (first["status"], first["updates"], second["status"], second["updates"]) == ("running", 1, "pending", 0)
    assert list(ck.list_checkpoints(first["run_dir"])) == [1]

    monkeypatch.setattr(train_mod._Recorder, "log", log)
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    with Store(tmp_path / "results.sqlite") as s:
        runs = s.select_runs()
    assert [(r["status"], r["updates"]) for r in runs] == [("finished", 4), ("finished", 4)]
    assert runs[0]["resumed_from"] == 1


def test_four_parallel_runs_write_every_row(tmp_path):
    cfg = write_config(tmp_path, updates=6, save_interval=3)
    res = subprocess.run(cgx_cmd(cfg, "run", "--task", "toy_push", "--method", "mc", "--seeds", "4", "--profile",
                                 "smoke", "--jobs", "4", "--json"),
                         cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout[res.stdout.index("{"):])
    assert summary["trained"] == 4 and summary["failed"] == 0
    with Store(tmp_path / "results.sqlite") as s:
        runs = s.runs_df()
        metrics = s.metrics_df()
        eps = s.episodes_df()
    assert sorted(runs["seed"]) == [0, 1, 2, 3] and set(runs["status"]) == {"finished"}
    per_run = metrics.groupby("run_id")["update"].nunique()
    assert per_run.tolist() == [6, 6, 6, 6]
    names = metrics.groupby("run_id")["name"].nunique()
    assert names.min() == names.max()  # no run lost a metric
    assert eps.groupby("run_id").size().tolist() == [4, 4, 4, 4]
    # on this machine's cores, 4 runs get threads split between them
    used = yaml.safe_load((tmp_path / "runs/toy_push/mc/seed0/config.yaml").read_text())
    share = max(1, len(os.sched_getaffinity(0)) // 4)
    assert used["config"]["profiles"]["smoke"]["torch_threads"] == share
    # the store records the same capped count (the evaluation reads it from there)
    with Store(tmp_path / "results.sqlite") as s:
        stored = [json.loads(c)["raw"]["profiles"]["smoke"]["torch_threads"] for c in s.runs_df(with_config=True)["config_json"]]
    assert stored == [share] * 4


@pytest.mark.parametrize("executor", ["submitit-local", "submitit-debug"])
def test_submitit_executor_path_completes_a_run(tmp_path, executor):
    cfg = write_config(tmp_path, updates=2, save_interval=1)
    res = subprocess.run(cgx_cmd(cfg, "run", "--task", "toy_push", "--method", "ppo+ws", "--seeds", "1", "--profile",
                                 "smoke", "--executor", executor),
                         cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr + res.stdout
    with Store(tmp_path / "results.sqlite") as s:
        (run,) = s.select_runs()
        assert run["status"] == "finished" and run["updates"] == 2
        assert len(s.episodes_df()) == 4
    assert (tmp_path / "runs/.submitit").is_dir()


def test_a_second_sweep_leaves_a_run_in_progress_to_its_owner(tmp_path):
    total = 400  # enough that the first sweep is still training when the second one has started up (idle cores)
    cfg = write_config(tmp_path, updates=total, save_interval=10, num_envs=32)
    db = tmp_path / "results.sqlite"
    cmd = cgx_cmd(cfg, "run", "--task", "toy_push", "--method", "mc", "--seeds", "1", "--profile", "smoke")
    first = subprocess.Popen(cmd, cwd=tmp_path, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while _updates(db, 0) < 2:
        assert first.poll() is None, first.stderr.read().decode()
        assert time.time() < deadline
        time.sleep(0.01)
    second = subprocess.run(cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    assert "running in another process" in second.stdout
    assert first.wait(timeout=300) == 0
    with Store(db) as s:
        (run,) = s.select_runs()
        assert run["status"] == "finished" and run["updates"] == total and run["resumes"] == 0
        assert len(s.episodes_df()) == 4


def test_a_resumed_run_gives_the_numbers_of_an_uninterrupted_one(tmp_path):
    """The checkpoint carries the env's episodes in progress, the RNG states and the logger buffers,
    so a run that crashed after checkpoint 3 and resumed ends with the same weights and the same
    per-update metrics as one that ran straight through (same seed, config and threads)."""
    import torch

    from cgx.config import read_yaml
    from cgx.experiments import checkpoints as ck
    from cgx.experiments.sweep import plan_runs
    from cgx.experiments.train import store_config, train

    cfg = write_config(tmp_path, updates=6, save_interval=3, num_envs=16)
    raw = read_yaml(cfg)

    def run(root: Path, crash_at: int | None):
        (spec,) = plan_runs(raw, str(cfg), tasks=["toy_push"], methods=["mc+ws"], ablations=None, seeds=[0],
                            profile="smoke", grid=[], runs_root=str(root / "runs"))
        db = root / "results.sqlite"
        with Store(db) as s:
            spec.run_id, _ = s.register_run(task=spec.task, method=spec.method, variant=spec.variant, seed=0,
                                            profile=spec.profile, config=store_config(spec),
                                            config_hash=spec.config_hash, total_updates=6, run_dir=spec.run_dir)

        def crash(info):
            if info["update"] == crash_at:
                raise RuntimeError("simulated crash")

        if crash_at is not None:
            with pytest.raises(RuntimeError, match="simulated crash"):
                train(spec, db, on_update=crash)
            assert max(ck.list_checkpoints(spec.run_dir)) == 3
        assert train(spec, db)["resumed_from"] == (3 if crash_at else 0)
        with Store(db) as s:
            m = s.metrics_df().drop(columns=["run_id"])
        m = m[~m["name"].isin(["samples_per_s", "loss/learning_time", "loss/collection_time"])]
        weights = torch.load(ck.checkpoint_path(spec.run_dir, 6), weights_only=False)["actor_state_dict"]
        return m.sort_values(["update", "name"]).reset_index(drop=True), weights

    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    straight, w_straight = run(tmp_path / "a", None)
    resumed, w_resumed = run(tmp_path / "b", 4)
    assert all(torch.equal(w_straight[k], w_resumed[k]) for k in w_straight)
    import pandas as pd

    pd.testing.assert_frame_equal(straight, resumed)


def test_a_resume_at_another_torch_thread_count_warns(tmp_path, capsys):
    """torch_threads is not in the config hash, but it moves the learner's last bits: a run that
    resumes at another count says so, and the store and run.json record the count it went on with."""
    import torch

    from cgx.config import read_yaml
    from cgx.experiments.executors import cap_threads
    from cgx.experiments.sweep import plan_runs
    from cgx.experiments.train import store_config, train

    cfg = write_config(tmp_path, updates=4, save_interval=2, num_envs=16, torch_threads=2)
    (spec,) = plan_runs(read_yaml(cfg), str(cfg), tasks=["toy_push"], methods=["mc"], ablations=None, seeds=[0],
                        profile="smoke", grid=[], runs_root=str(tmp_path / "runs"))
    db = tmp_path / "results.sqlite"
    with Store(db) as s:
        spec.run_id, _ = s.register_run(task=spec.task, method=spec.method, variant=spec.variant, seed=0,
                                        profile=spec.profile, config=store_config(spec),
                                        config_hash=spec.config_hash, total_updates=4, run_dir=spec.run_dir)

    def crash(info):
        if info["update"] == 3:
            raise RuntimeError("simulated crash")

    threads = torch.get_num_threads()
    try:
        with pytest.raises(RuntimeError, match="simulated crash"):
            train(spec, db, on_update=crash)
        capsys.readouterr()
        one = cap_threads(spec, 1)
        assert one.config_hash == spec.config_hash and train(one, db)["resumed_from"] == 2
    finally:
        torch.set_num_threads(threads)
    assert "resumes at update 2" in capsys.readouterr().err and "torch_threads 2 -> 1" in (
        tmp_path / "runs/toy_push/mc/seed0/train.log").read_text()
    with Store(db) as s:
        row = s.get_run(spec.run_id)
    assert json.loads(row["versions"])["torch_threads"] == "1"
    assert json.loads(row["config_json"])["raw"]["profiles"]["smoke"]["torch_threads"] == 1
    meta = json.loads((tmp_path / "runs/toy_push/mc/seed0/run.json").read_text())
    assert meta["versions"]["torch_threads"] == "1"


def test_a_dead_pool_worker_marks_its_runs_failed_instead_of_stopping_the_sweep(tmp_path):
    from cgx.config import read_yaml
    from cgx.experiments.executors import _run_pool
    from cgx.experiments.sweep import plan_runs
    from cgx.experiments.train import store_config

    from experiments_helpers import die_on_seed_1

    cfg = write_config(tmp_path, updates=2, save_interval=1)
    specs = plan_runs(read_yaml(cfg), str(cfg), tasks=["toy_push"], methods=["ppo"], ablations=None, seeds=[0, 1],
                      profile="smoke", grid=[], runs_root=str(tmp_path / "runs"))
    db = tmp_path / "results.sqlite"
    with Store(db) as s:
        for spec in specs:
            spec.run_id, _ = s.register_run(task=spec.task, method=spec.method, variant=spec.variant, seed=spec.seed,
                                            profile=spec.profile, config=store_config(spec),
                                            config_hash=spec.config_hash, total_updates=2, run_dir=spec.run_dir)
    results = _run_pool([s.to_json() for s in specs], str(db), 2, 1, True, None, None, 0.1, worker=die_on_seed_1)
    by_seed = {r["key"].rsplit("seed", 1)[1]: r for r in results}
    assert by_seed["1"]["status"] == "failed" and "worker process died" in by_seed["1"]["error"]
    with Store(db) as s:
        rows = {r["seed"]: r for r in s.select_runs()}
    assert rows[1]["status"] == "failed" and "re-run to resume" in rows[1]["error"]
    # the other run either finished before the pool broke or is failed the same way: never lost
    assert rows[0]["status"] in ("finished", "failed") and by_seed["0"]["status"] == rows[0]["status"]



def test_an_interrupted_run_carried_in_an_export_resumes_on_another_machine(tmp_path, monkeypatch):
    """`cgx db export --carry` takes an unfinished run's newest checkpoint (and every row of the
    metrics the reports read, even with --for-reports); `cgx db import` in a fresh folder puts it
    where `cgx run` looks, and the resumed run ends with the weights and report metrics of a run
    that went straight through (all metrics, carried without --for-reports). A second import onto
    a folder that holds checkpoints is refused before the store is written."""
    import pandas as pd
    import torch
    from typer.testing import CliRunner

    from cgx.cli import app
    from cgx.experiments import checkpoints as ck
    from cgx.experiments.train import train

    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    cfg = write_config(tmp_path, updates=6, save_interval=3, num_envs=16)

    def cgx(where: Path, *args: str):
        where.mkdir(exist_ok=True)
        monkeypatch.chdir(where)
        result = CliRunner().invoke(app, ["-c", str(cfg), *args])
        return result

    def trained(root: Path, crash_at: int | None):
        spec = registered_run(cfg, root, "mc+ws", 6)

        def crash(info):
            if info["update"] == crash_at:
                raise RuntimeError("simulated crash")

        if crash_at is None:
            train(spec, root / "results.sqlite")
        else:
            with pytest.raises(RuntimeError, match="simulated crash"):
                train(spec, root / "results.sqlite", on_update=crash)
        return spec

    def metrics(db: Path, reports_only: bool = False):
        from cgx.store.thin import report_metric

        with Store(db) as s:
            m = s.metrics_df().drop(columns=["run_id"])
        m = m[~m["name"].isin(["samples_per_s", "loss/learning_time", "loss/collection_time"])]
        if reports_only:
            m = m[report_metric(m["name"]).to_numpy()]
        return m.sort_values(["update", "name"]).reset_index(drop=True)

    straight = trained(tmp_path / "straight", None)
    trained(tmp_path / "a", crash_at=5)  # checkpoint 3, metrics to update 5
    out = cgx(tmp_path / "a", "db", "export", "--csv", str(tmp_path / "carry"), "--for-reports", "--carry",
              "--gzip", "metrics", "--gzip", "runs")  # as reports/make_reports.sh, and runs.csv gzipped too
    assert out.exit_code == 0, out.output
    assert [p.name for p in (tmp_path / "carry/checkpoints/1").iterdir()] == ["model_3.pt"]
    # the checkpoint holds the training time to update 3, less than the row's (to update 4)
    at_3 = torch.load(tmp_path / "carry/checkpoints/1/model_3.pt", weights_only=False)["infos"]["train_seconds"]
    with Store(tmp_path / "a/results.sqlite") as s:
        assert 0 < at_3 < s.get_run(1)["train_seconds"]

    # a copy that fails part-way leaves no store, no rows and no checkpoint behind
    import cgx.store.carry as carry

    def full_disk(src, dst):
        Path(dst).write_bytes(b"partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(carry.shutil, "copyfile", full_disk)
    out = cgx(tmp_path / "b", "db", "import", "--csv", str(tmp_path / "carry"))
    assert out.exit_code != 0 and isinstance(out.exception, OSError)
    assert not (tmp_path / "b/results.sqlite").exists() and not list((tmp_path / "b").rglob("*model_*"))
    monkeypatch.undo()
    monkeypatch.setenv("OMP_NUM_THREADS", "1")

    out = cgx(tmp_path / "b", "db", "import", "--csv", str(tmp_path / "carry"))
    assert out.exit_code == 0, out.output
    assert "1 checkpoints" in out.output and "resumes it" in out.output
    out = cgx(tmp_path / "b", "run", "--task", "toy_push", "--method", "mc+ws", "--seed-list", "0",
              "--profile", "smoke", "--no-eval", "--jobs", "1")
    assert out.exit_code == 0, out.output
    with Store(tmp_path / "b/results.sqlite") as s:
        (row,) = s.select_runs()
    assert row["status"] == "finished" and row["resumed_from"] == 3 and row["train_seconds"] > at_3
    assert row["run_dir"] == str((tmp_path / "b/runs/toy_push/mc+ws/seed0").resolve())
    final = lambda run_dir: torch.load(ck.checkpoint_path(run_dir, 6), weights_only=False)["actor_state_dict"]  # noqa: E731
    w_straight, w_carried = final(straight.run_dir), final(row["run_dir"])
    assert all(torch.equal(w_straight[k], w_carried[k]) for k in w_straight)
    pd.testing.assert_frame_equal(metrics(tmp_path / "straight/results.sqlite", reports_only=True),
                                  metrics(tmp_path / "b/results.sqlite", reports_only=True))
    assert len(metrics(tmp_path / "b/results.sqlite")) < len(metrics(tmp_path / "straight/results.sqlite"))

    # the run is finished now: exporting again drops its carried checkpoint
    out = cgx(tmp_path / "b", "db", "export", "--csv", str(tmp_path / "carry"), "--carry")
    assert out.exit_code == 0 and not (tmp_path / "carry/checkpoints/1").exists()

    # a folder that already holds the run's checkpoints is not overwritten, and no store is left
    out = cgx(tmp_path / "a", "db", "export", "--csv", str(tmp_path / "carry2"), "--carry")
    assert out.exit_code == 0, out.output
    out = cgx(tmp_path / "b", "db", "import", "--csv", str(tmp_path / "carry2"), "--db", "other.sqlite")
    assert out.exit_code != 0 and "already holds checkpoints" in out.output
    assert not (tmp_path / "b/other.sqlite").exists()

    # carried without --for-reports, the resumed run has every metric of the straight one
    out = cgx(tmp_path / "c", "db", "import", "--csv", str(tmp_path / "carry2"))
    assert out.exit_code == 0, out.output
    out = cgx(tmp_path / "c", "run", "--task", "toy_push", "--method", "mc+ws", "--seed-list", "0",
              "--profile", "smoke", "--no-eval", "--jobs", "1")
    assert out.exit_code == 0, out.output
    pd.testing.assert_frame_equal(metrics(tmp_path / "straight/results.sqlite"), metrics(tmp_path / "c/results.sqlite"))


@pytest.mark.parametrize("text, seconds", [("90m", 5400), ("2h", 7200), ("1h30m", 5400), ("45s", 45),
                                           ("1.5", 90), (" 2H ", 7200)])
def test_time_limits_parse(text, seconds):
    from cgx.experiments.sweep import parse_duration

    assert parse_duration(text) == seconds


@pytest.mark.parametrize("text", ["", "abc", "5 min", "0", "-3", "h"])
def test_bad_time_limits_name_the_option(text):
    from cgx.errors import CgxError
    from cgx.experiments.sweep import parse_duration

    with pytest.raises(CgxError, match="--time-limit"):
        parse_duration(text)


def test_a_run_past_the_time_limit_checkpoints_stops_and_resumes_to_the_same_numbers(tmp_path, monkeypatch):
    """--time-limit: the run saves a checkpoint after the update that ends past the deadline (here
    update 1, off the save interval), stays resumable (row running, shown interrupted), and the
    resumed run ends with the weights of a run that went straight through. A run the deadline
    finds not started is left as it is."""
    import types

    import torch
    from typer.testing import CliRunner

    import cgx.experiments.executors as executors
    import cgx.experiments.sweep as sweep
    from cgx.cli import app
    from cgx.experiments import checkpoints as ck
    from cgx.experiments.cli import status_rows
    from cgx.experiments.train import train

    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    cfg = write_config(tmp_path, updates=6, save_interval=3, num_envs=16)

    def registered(root: Path):
        return registered_run(cfg, root, "mc", 6)

    straight = registered(tmp_path / "straight")
    train(straight, tmp_path / "straight/results.sqlite")

    spec = registered(tmp_path / "limited")
    db = str(tmp_path / "limited/results.sqlite")
    assert executors.run_one(spec.to_json(), db, True, None, deadline=0.0)["status"] == "not started"
    assert not ck.list_checkpoints(spec.run_dir)
    # the deadline has not passed when the run starts (executors' clock), and has by update 1 (train's)
    monkeypatch.setattr(executors, "time", types.SimpleNamespace(time=lambda: 0.0))
    out = executors.run_one(spec.to_json(), db, True, None, deadline=1.0)
    monkeypatch.undo()
    assert out["status"] == "stopped" and "time limit" in out["error"]
    assert list(ck.list_checkpoints(spec.run_dir)) == [1]
    with Store(db) as s:
        (row,) = status_rows(s)
    assert row["status"] == "running" and row["shown_status"] == "interrupted" and row["updates"] == 1

    assert train(spec, db)["resumed_from"] == 1
    final = lambda d: torch.load(ck.checkpoint_path(d, 6), weights_only=False)["actor_state_dict"]  # noqa: E731
    a, b = final(straight.run_dir), final(spec.run_dir)
    assert all(torch.equal(a[k], b[k]) for k in a)

    # the CLI: a limit that has passed leaves every run as it was, says so, and exits 0
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    monkeypatch.setattr(sweep, "parse_duration", lambda text, option="--time-limit": -1e9)
    result = CliRunner().invoke(app, ["-c", str(cfg), "run", "--task", "toy_push", "--method", "mc", "--seeds", "2",
                                      "--profile", "smoke", "--jobs", "1", "--time-limit", "5m"])
    assert result.exit_code == 0, result.output
    assert "0 stopped at a checkpoint, 2 not started" in result.output
    with Store(tmp_path / "results.sqlite") as s:
        assert [r["status"] for r in s.select_runs()] == ["pending", "pending"]
