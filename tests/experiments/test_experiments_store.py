"""The results store: schema as in the contract, idempotent writes, skip/force, parallel writers."""

from __future__ import annotations

import gzip
import multiprocessing as mp
import sqlite3
import time

import pytest
from cgx.errors import CgxError

from cgx.store import Store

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
        with pytest.raises(sqlite3.IntegrityError):  # outcome must be one of the run's (NULL runs.outcomes: the five)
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


def _filled_store(path):
    """Two runs (one with a variant, one interrupted), metrics with a NaN, episodes with NULLs."""
    s = Store(path)
    a, _ = s.register_run(**RUN)
    b, _ = s.register_run(**{**RUN, "variant": "lr=1e-4", "seed": 3, "config_hash": "def"})
    s.start_run(a, git_commit="c0ffee", git_dirty=False, versions={"mujoco": "4.0.0"})
    for u in (1, 2):
        s.record_update(a, u, {"success_rate": 0.25 * u, "loss": float("nan"), "lr": 1 / 3},
                        samples=10 * u, samples_per_s=5.5, train_seconds=1.25 * u)
    s.write_episodes(a, 2, True, [{"episode": 0, "outcome": "success", "success": True, "completion_time": 1.5,
                                   "final_distance": 0.1, "hook_height": 0.3},
                                  {"episode": 1, "outcome": "timeout", "success": False}])
    s.finish_run(a)
    s.start_run(b, git_commit=None, git_dirty=None)
    s.record_update(b, 1, {"success_rate": 0.0}, samples=10, samples_per_s=None, train_seconds=0.5)
    return s


def _dump(path):
    with sqlite3.connect(path) as c:
        return {t: c.execute(f"SELECT * FROM {t} ORDER BY 1, 2, 3").fetchall() for t in ("runs", "metrics", "episodes")}


def test_csv_import_gives_back_the_exported_store_exactly(tmp_path):
    with _filled_store(tmp_path / "a.sqlite") as s:
        s.export_csv(tmp_path / "csv")
    with Store(tmp_path / "b.sqlite") as t:
        assert t.import_csv(tmp_path / "csv") == {"runs": 2, "metrics": 7, "episodes": 2}
        assert t.register_run(**RUN)[1] == "skip"  # the imported finished run is not trained again
        t.export_csv(tmp_path / "again")
    assert _dump(tmp_path / "a.sqlite") == _dump(tmp_path / "b.sqlite")
    for name in ("runs.csv", "metrics.csv", "episodes.csv"):
        assert (tmp_path / "csv" / name).read_bytes() == (tmp_path / "again" / name).read_bytes()


def test_csv_import_reads_runs_alone_and_refuses_clashes_whole(tmp_path):
    with _filled_store(tmp_path / "a.sqlite") as s:
        s.export_csv(tmp_path / "runs-only", ["runs"])
        s.export_csv(tmp_path / "csv")
        before = _dump(tmp_path / "a.sqlite")
        with pytest.raises(CgxError, match=r"runs.csv: run 1 \(toy_push mc\+ws - seed 0\) clashes with run 1"):
            s.import_csv(tmp_path / "csv")
    assert _dump(tmp_path / "a.sqlite") == before
    with Store(tmp_path / "b.sqlite") as t:
        assert t.import_csv(tmp_path / "runs-only") == {"runs": 2}
        assert len(t.metrics_df()) == 0 and len(t.runs_df()) == 2


@pytest.mark.parametrize("table, edit, message", [
    ("episodes", lambda text: text.replace("\n1,", "\n9,", 1), "episodes.csv: run_id 9 is in no runs.csv row"),
    ("metrics", lambda text: text.replace("success_rate,0.5", "success_rate,half"),
     r"metrics.csv, line \d+: 'value' = 'half' is not real"),
    ("runs", lambda text: text.replace("config_hash", "hash", 1), "runs.csv: unknown column 'hash'"),
])
def test_csv_import_names_the_bad_file_and_writes_nothing(tmp_path, table, edit, message):
    with _filled_store(tmp_path / "a.sqlite") as s:
        s.export_csv(tmp_path / "csv")
    path = tmp_path / "csv" / f"{table}.csv"
    path.write_text(edit(path.read_text()))
    with Store(tmp_path / "b.sqlite") as t:
        with pytest.raises(CgxError, match=message):
            t.import_csv(tmp_path / "csv")
        assert len(t.runs_df()) == 0 and len(t.episodes_df()) == 0
    with pytest.raises(CgxError, match="no such file"):
        Store(tmp_path / "c.sqlite").import_csv(tmp_path / "nowhere")


def test_gzipped_export_is_byte_stable_and_imports_like_the_plain_one(tmp_path):
    with _filled_store(tmp_path / "a.sqlite") as s:
        s.export_csv(tmp_path / "csv")
        paths = s.export_csv(tmp_path / "gz", gzip=["metrics", "runs"])
        assert [p.name for p in paths] == ["runs.csv.gz", "metrics.csv.gz", "episodes.csv"]
        first = paths[1].read_bytes()
        time.sleep(1.1)  # the gzip header's time would differ by now
        s.export_csv(tmp_path / "gz", gzip=["metrics", "runs"])
        assert paths[1].read_bytes() == first
        assert gzip.decompress(first) == (tmp_path / "csv" / "metrics.csv").read_bytes()
        s.export_csv(tmp_path / "csv", ["metrics"], gzip=["metrics"])  # the plain file it replaces goes
        assert not (tmp_path / "csv" / "metrics.csv").exists() and (tmp_path / "csv" / "metrics.csv.gz").is_file()
        with pytest.raises(CgxError, match="--gzip 'metric': no such table"):
            s.export_csv(tmp_path / "bad", gzip=["metric"])
    assert not (tmp_path / "bad").exists()
    with Store(tmp_path / "b.sqlite") as t:
        assert t.import_csv(tmp_path / "gz") == {"runs": 2, "metrics": 7, "episodes": 2}
    assert _dump(tmp_path / "a.sqlite") == _dump(tmp_path / "b.sqlite")


def test_import_refuses_both_forms_of_a_table_and_a_broken_gzip(tmp_path):
    with _filled_store(tmp_path / "a.sqlite") as s:
        s.export_csv(tmp_path / "csv", gzip=["metrics"])
    (tmp_path / "csv" / "metrics.csv").write_text("run_id,update,name,value\n")
    with Store(tmp_path / "b.sqlite") as t:
        with pytest.raises(CgxError, match="metrics.csv and metrics.csv.gz: both are there"):
            t.import_csv(tmp_path / "csv")
        (tmp_path / "csv" / "metrics.csv").unlink()
        gz = tmp_path / "csv" / "metrics.csv.gz"
        gz.write_bytes(gz.read_bytes()[:30])  # cut short, as by an interrupted copy
        with pytest.raises(CgxError, match=r"metrics.csv.gz: unreadable"):
            t.import_csv(tmp_path / "csv")
        assert len(t.runs_df()) == 0


def test_an_older_store_gains_the_versions_column(tmp_path):
    db = tmp_path / "old.sqlite"
    with sqlite3.connect(db) as c:  # the runs table as it was before `versions`
        c.execute("""CREATE TABLE runs (id INTEGER PRIMARY KEY, task TEXT NOT NULL, method TEXT NOT NULL,
                     variant TEXT NOT NULL DEFAULT '', seed INTEGER NOT NULL, profile TEXT NOT NULL,
                     config_json TEXT NOT NULL, config_hash TEXT NOT NULL, git_commit TEXT, git_dirty INTEGER,
                     status TEXT NOT NULL DEFAULT 'pending', started_at TEXT, finished_at TEXT,
                     updates INTEGER NOT NULL DEFAULT 0, total_updates INTEGER NOT NULL DEFAULT 0,
                     samples INTEGER NOT NULL DEFAULT 0, samples_per_s REAL, train_seconds REAL NOT NULL DEFAULT 0,
                     run_dir TEXT, error TEXT, resumes INTEGER NOT NULL DEFAULT 0, resumed_from INTEGER,
                     UNIQUE (config_hash, seed))""")
        c.execute("INSERT INTO runs (task, method, seed, profile, config_json, config_hash) "
                  "VALUES ('t', 'm', 0, 'p', '{}', 'h')")
    with Store(db) as s:
        assert _columns(db, "runs")[-2:] == ["versions", "outcomes"]  # the columns added since, in a new store's order
        before = s.start_run(1, git_commit=None, git_dirty=None, versions={"mujoco": "4.0.0", "torch": "2.13.0"})
        assert before["versions"] is None and s.get_run(1)["versions"] == '{"mujoco": "4.0.0", "torch": "2.13.0"}'
        assert list(s.runs_df()["versions"]) == ['{"mujoco": "4.0.0", "torch": "2.13.0"}']


def test_version_changes_name_each_library_that_moved():
    from cgx.experiments.train import library_versions, version_changes

    now = {"python": "3.11.7", "mujoco": "4.1.0", "torch": "2.13.0"}
    assert version_changes('{"python": "3.11.7", "mujoco": "4.0.0", "torch": "2.13.0"}', now) == [
        "mujoco 4.0.0 -> 4.1.0"]
    assert version_changes(None, now) == [] and version_changes("", now) == []
    assert version_changes({"mujoco": "4.1.0"}, now) == []  # a library not recorded then is no change
    assert {"python", "mujoco", "torch", "rsl-rl-lib", "numpy"} <= set(library_versions())


def test_a_retried_failure_is_not_reported_again(tmp_path):
    import io

    from rich.console import Console

    from cgx.experiments.progress import SweepProgress

    with Store(tmp_path / "r.sqlite") as s:
        rid, _ = s.register_run(**RUN)
        s.fail_run(rid, "TypeError: old")
        out = io.StringIO()
        prog = SweepProgress(tmp_path / "r.sqlite", [{"run_id": rid, "key": "k", "total_updates": 3}],
                             console=Console(file=out, width=120))
        with prog:
            prog.poll()  # the worker has not picked it up yet: still the old failure
            assert "failed" not in out.getvalue()
            s.start_run(rid, git_commit=None, git_dirty=None)
            prog.poll()
            s.fail_run(rid, "ValueError: new")
            prog.poll()
        assert "failed: ValueError: new" in out.getvalue() and "old" not in out.getvalue()
