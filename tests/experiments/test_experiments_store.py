"""The results store: schema as in the contract, idempotent writes, skip/force, parallel writers."""

from __future__ import annotations

import multiprocessing as mp
import sqlite3

import pytest
from cgx.errors import CgxError

from cgx.experiments.store import Store

RUN = dict(task="toy_push", method="mc+ws", variant="", seed=0, profile="smoke", config={"a": 1},
           config_hash="abc", total_updates=3, run_dir="/tmp/x")


def _columns(path, table):
    with sqlite3.connect(path) as c:
        return [r[1] for r in c.execute(f"PRAGMA table_info({table})")]


def test_schema_matches_the_contract_and_uses_wal(tmp_path):
    db = tmp_path / "r.sqlite"
    Store(db).close()
    assert _columns(db, "runs")[:19] == [
        "id", "task", "method", "variant", "seed", "profile", "config_json", "config_hash", "git_commit",
        "git_dirty", "status", "started_at", "finished_at", "updates", "total_updates", "samples",
        "samples_per_s", "train_seconds", "run_dir"]
    assert _columns(db, "metrics") == ["run_id", "update", "name", "value"]
    assert _columns(db, "episodes") == [
        "run_id", "checkpoint", "episode", "outcome", "success", "completion_time", "final_distance", "max_tilt",
        "displacement", "deterministic", "extras_json"]
    with sqlite3.connect(db) as c:
        assert c.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        with pytest.raises(sqlite3.IntegrityError):  # UNIQUE(config_hash, seed)
            for _ in range(2):
                c.execute("INSERT INTO runs (task, method, seed, profile, config_json, config_hash) "
                          "VALUES ('t', 'm', 0, 'p', '{}', 'h')")
        with pytest.raises(sqlite3.IntegrityError):  # outcome must be one of the five
            c.execute("INSERT INTO episodes (run_id, checkpoint, episode, outcome, success, deterministic) "
                      "VALUES (1, 1, 0, 'exploded', 0, 1)")


def test_register_skip_resume_and_force(tmp_path):
    with Store(tmp_path / "r.sqlite") as s:
        rid, action = s.register_run(**RUN)
        assert action == "new"
        assert s.register_run(**RUN) == (rid, "resume")  # pending: not finished yet
        s.start_run(rid, git_commit="c0ffee", git_dirty=True)
        s.record_update(rid, 1, {"success_rate": 0.5}, samples=10, samples_per_s=5.0, train_seconds=2.0)
        s.write_episodes(rid, 1, True, [{"episode": 0, "outcome": "success", "success": True}])
        s.finish_run(rid)
        assert s.register_run(**RUN) == (rid, "skip")
        assert s.register_run(**{**RUN, "seed": 1})[1] == "new"
        assert s.register_run(**RUN, force=True) == (rid, "restart")
        row = s.get_run(rid)
        assert row["status"] == "pending" and row["updates"] == 0
        assert len(s.metrics_df()) == 0 and len(s.episodes_df()) == 0


def test_rewrites_are_idempotent_and_resume_drops_rows_past_the_checkpoint(tmp_path):
    with Store(tmp_path / "r.sqlite") as s:
        rid, _ = s.register_run(**RUN)
        s.start_run(rid, git_commit=None, git_dirty=None)
        for u in (1, 2, 3):
            s.record_update(rid, u, {"success_rate": u / 10, "weight/task": 0.75}, samples=u * 10,
                            samples_per_s=1.0, train_seconds=u)
        s.record_update(rid, 2, {"success_rate": 0.9}, samples=20, samples_per_s=1.0, train_seconds=2)
        m = s.metrics_df()
        assert len(m) == 6 and m.query("update == 2 and name == 'success_rate'")["value"].item() == 0.9
        s.start_run(rid, git_commit=None, git_dirty=None, resumed_from=1, updates=1)
        assert sorted(s.metrics_df()["update"].unique()) == [1]
        row = s.get_run(rid)
        assert row["resumes"] == 1 and row["resumed_from"] == 1 and row["updates"] == 1
        eps = [{"episode": i, "outcome": "timeout", "success": False, "final_distance": float("nan"),
                "joint_limit_fraction": 0.25} for i in range(3)]
        assert s.write_episodes(rid, 3, True, eps) == 3
        assert s.write_episodes(rid, 3, True, eps[:2]) == 2  # replaces, never appends
        df = s.episodes_df()
        assert len(df) == 2 and set(df["task"]) == {"toy_push"} and df["joint_limit_fraction"].tolist() == [0.25, 0.25]
        assert df["final_distance"].isna().all()  # NaN stored as NULL, read back as NaN


def _writer(db, worker, n_updates):
    with Store(db, timeout=60) as s:
        rid, _ = s.register_run(**{**RUN, "seed": worker})
        s.start_run(rid, git_commit=None, git_dirty=None)
        for u in range(1, n_updates + 1):
            s.record_update(rid, u, {f"m{i}": float(u * i) for i in range(5)}, samples=u, samples_per_s=1.0,
                            train_seconds=0.0)
        s.write_episodes(rid, n_updates, True,
                         [{"episode": i, "outcome": "success", "success": True} for i in range(20)])
        s.finish_run(rid)


def test_parallel_writers_never_lose_a_row(tmp_path):
    db = str(tmp_path / "r.sqlite")
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_writer, args=(db, w, 60)) for w in range(4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    assert [p.exitcode for p in procs] == [0, 0, 0, 0]
    with Store(db) as s:
        runs = s.runs_df()
        assert len(runs) == 4 and set(runs["status"]) == {"finished"}
        assert len(s.metrics_df()) == 4 * 60 * 5
        assert len(s.episodes_df()) == 4 * 20


def test_csv_export_writes_the_three_tables(tmp_path):
    with Store(tmp_path / "r.sqlite") as s:
        rid, _ = s.register_run(**RUN)
        s.record_update(rid, 1, {"a": 1.0}, samples=1, samples_per_s=None, train_seconds=0.0)
        paths = s.export_csv(tmp_path / "csv")
    assert [p.name for p in paths] == ["runs.csv", "metrics.csv", "episodes.csv"]
    assert "config_hash" in paths[0].read_text().splitlines()[0]
    assert len(paths[1].read_text().splitlines()) == 2


def test_csv_export_of_chosen_tables_and_a_bad_name(tmp_path):
    with Store(tmp_path / "r.sqlite") as s:
        rid, _ = s.register_run(**RUN)
        paths = s.export_csv(tmp_path / "csv", ["runs", "episodes"])
        assert [p.name for p in paths] == ["runs.csv", "episodes.csv"]
        assert not (tmp_path / "csv" / "metrics.csv").exists()
        with pytest.raises(CgxError, match="--table 'metric'"):
            s.export_csv(tmp_path / "csv2", ["metric"])
    assert not (tmp_path / "csv2").exists()  # nothing half-written
