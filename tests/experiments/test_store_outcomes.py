"""Outcome sets as data in the store: a run's declared set (runs.outcomes), the check of every
episode against it, the migration of a store whose episodes were held to cgx's five names by a
CHECK, and the export/import of the set."""

from __future__ import annotations

import sqlite3

import pytest

from cgx.contracts import OUTCOMES
from cgx.contracts.outcome_sets import outcome_set
from cgx.errors import CgxError
from cgx.store import Store
from cgx.store.migrate import migrate

RUN = dict(task="box_push", method="mc+ws", variant="", seed=0, profile="smoke", config={"a": 1},
           config_hash="abc", total_updates=2, run_dir="/tmp/x")
CYLINDER = ("success", "too_slow", "missed_contact", "fell_off")

# The schema as cgx wrote it before outcome sets: no runs.outcomes, a CHECK on episodes.outcome.
OLD_SCHEMA = [
    """CREATE TABLE runs (id INTEGER PRIMARY KEY, task TEXT NOT NULL, method TEXT NOT NULL,
        variant TEXT NOT NULL DEFAULT '', seed INTEGER NOT NULL, profile TEXT NOT NULL, config_json TEXT NOT NULL,
        config_hash TEXT NOT NULL, git_commit TEXT, git_dirty INTEGER, status TEXT NOT NULL DEFAULT 'pending'
        CHECK (status IN ('pending', 'running', 'finished', 'failed')), started_at TEXT, finished_at TEXT,
        updates INTEGER NOT NULL DEFAULT 0, total_updates INTEGER NOT NULL DEFAULT 0,
        samples INTEGER NOT NULL DEFAULT 0, samples_per_s REAL, train_seconds REAL NOT NULL DEFAULT 0,
        run_dir TEXT, error TEXT, resumes INTEGER NOT NULL DEFAULT 0, resumed_from INTEGER, versions TEXT,
        UNIQUE (config_hash, seed))""",
    """CREATE TABLE metrics (run_id INTEGER NOT NULL REFERENCES runs(id), "update" INTEGER NOT NULL,
        name TEXT NOT NULL, value REAL, PRIMARY KEY (run_id, "update", name))""",
    """CREATE TABLE episodes (run_id INTEGER NOT NULL REFERENCES runs(id), checkpoint INTEGER NOT NULL,
        episode INTEGER NOT NULL, outcome TEXT NOT NULL
            CHECK (outcome IN ('success', 'collision', 'tipover', 'missed_contact', 'timeout')),
        success INTEGER NOT NULL, completion_time REAL, final_distance REAL, max_tilt REAL, displacement REAL,
        deterministic INTEGER NOT NULL, extras_json TEXT NOT NULL DEFAULT '{}',
        PRIMARY KEY (run_id, checkpoint, episode, deterministic))""",
    "CREATE INDEX runs_by_name ON runs (task, method, variant, seed)",
]


def _fill(s: Store) -> None:
    """Two runs of cgx's tasks: metrics, episodes of both rules, NULLs and a task extra."""
    a, _ = s.register_run(**RUN)
    b, _ = s.register_run(**{**RUN, "task": "chair_transport", "seed": 1, "config_hash": "def"})
    s.start_run(a, git_commit="c0ffee", git_dirty=False, versions={"mujoco": "4.0.0"})
    s.record_update(a, 1, {"success_rate": 0.5, "loss": float("nan")}, samples=10, samples_per_s=2.5, train_seconds=1.5)
    for det in (True, False):
        s.write_episodes(a, 2, det, [{"episode": i, "outcome": o, "success": o == "success", "completion_time": 1.5,
                                      "hook_height": 0.25 * i} for i, o in enumerate(OUTCOMES)])
    s.write_episodes(b, 2, True, [{"episode": 0, "outcome": "tipover", "success": False, "final_distance": float("nan")}])
    s.finish_run(a)


def _old_store(path, rows_from) -> None:
    """A store in the old schema holding the rows of ``rows_from`` (a store in the current one)."""
    with sqlite3.connect(path) as c:
        for stmt in OLD_SCHEMA:
            c.execute(stmt)
        c.execute("ATTACH DATABASE ? AS new", [str(rows_from)])
        c.execute("INSERT INTO runs SELECT id, task, method, variant, seed, profile, config_json, config_hash, "
                  "git_commit, git_dirty, status, started_at, finished_at, updates, total_updates, samples, "
                  "samples_per_s, train_seconds, run_dir, error, resumes, resumed_from, versions FROM new.runs")
        for table in ("metrics", "episodes"):
            c.execute(f"INSERT INTO {table} SELECT * FROM new.{table}")
        c.commit()
        c.execute("DETACH DATABASE new")
        with pytest.raises(sqlite3.IntegrityError):  # what the old store refuses
            c.execute("INSERT INTO episodes (run_id, checkpoint, episode, outcome, success, deterministic) "
                      "VALUES (1, 3, 0, 'fell_off', 0, 1)")


def _dump(path) -> dict:
    with sqlite3.connect(path) as c:
        return {t: c.execute(f"SELECT * FROM {t} ORDER BY 1, 2, 3, 4").fetchall() for t in ("metrics", "episodes")}


def test_an_old_store_is_migrated_keeping_every_row_key_and_export_byte(tmp_path):
    with Store(tmp_path / "new.sqlite") as s:
        _fill(s)
        s.export_csv(tmp_path / "expected")
    _old_store(tmp_path / "old.sqlite", tmp_path / "new.sqlite")
    before = _dump(tmp_path / "old.sqlite")
    with Store(tmp_path / "old.sqlite") as s:
        s.export_csv(tmp_path / "migrated")
        sql = s.db.execute("SELECT sql FROM sqlite_master WHERE name = 'episodes'").fetchone()[0]
        assert "CHECK (" not in sql.upper()
        pk = [r[1] for r in sorted(s.db.execute("PRAGMA table_info(episodes)").fetchall(), key=lambda r: r[5]) if r[5]]
        assert pk == ["run_id", "checkpoint", "episode", "deterministic"]
        assert migrate(s.db) == []  # done once: a second open changes nothing
    assert _dump(tmp_path / "old.sqlite") == before
    for name in ("runs.csv", "metrics.csv", "episodes.csv"):
        assert (tmp_path / "migrated" / name).read_bytes() == (tmp_path / "expected" / name).read_bytes(), name
    assert (tmp_path / "migrated" / "runs.csv").read_text().splitlines()[0].endswith(",versions")  # outcomes all NULL

    with Store(tmp_path / "old.sqlite") as s:  # the migrated store takes a task's own outcomes where declared
        c, _ = s.register_run(**{**RUN, "task": "cylinder_push", "seed": 2, "config_hash": "cyl"})
        rows = [{"episode": i, "outcome": o, "success": o == "success"} for i, o in enumerate(CYLINDER)]
        with pytest.raises(CgxError, match=r"run 3 \(cylinder_push\): outcome 'too_slow' is not one its task declares"):
            s.write_episodes(c, 2, True, rows)  # not declared: cgx's five
        assert s.write_episodes(c, 2, True, rows, outcomes=CYLINDER) == 4
        assert s.run_outcomes(c) == CYLINDER and s.run_outcomes(1) == OUTCOMES
        with pytest.raises(CgxError, match=r"run 1 \(box_push\): outcome 'too_slow' is not one"):
            s.write_episodes(1, 2, True, rows)  # the old runs keep cgx's five
        assert sorted(s.episodes_df().query("run_id == 3")["outcome"]) == sorted(CYLINDER)
    assert _dump(tmp_path / "old.sqlite")["episodes"][: len(before["episodes"])] == before["episodes"]


def test_the_trigger_holds_any_writer_to_the_runs_outcome_set(tmp_path):
    with Store(tmp_path / "r.sqlite") as s:
        a, _ = s.register_run(**{**RUN, "task": "cylinder_push"})
        s.write_episodes(a, 1, True, [{"episode": 0, "outcome": "fell_off", "success": False}], outcomes=CYLINDER)
    with sqlite3.connect(tmp_path / "r.sqlite") as c:
        c.execute("INSERT INTO episodes (run_id, checkpoint, episode, outcome, success, deterministic) "
                  "VALUES (1, 1, 1, 'too_slow', 0, 1)")
        with pytest.raises(sqlite3.IntegrityError, match="not an outcome its run declares"):
            c.execute("INSERT INTO episodes (run_id, checkpoint, episode, outcome, success, deterministic) "
                      "VALUES (1, 1, 2, 'tipover', 0, 1)")


def test_a_new_declared_set_must_cover_the_runs_other_evaluations(tmp_path):
    with Store(tmp_path / "r.sqlite") as s:
        a, _ = s.register_run(**{**RUN, "task": "cylinder_push"})
        s.write_episodes(a, 1, True, [{"episode": 0, "outcome": "fell_off", "success": False}], outcomes=CYLINDER)
        with pytest.raises(CgxError, match=r"its stored episodes end in 'fell_off', which its task no longer declares"):
            s.write_episodes(a, 2, True, [{"episode": 0, "outcome": "success", "success": True}],
                             outcomes=("success", "too_slow"))
        assert s.run_outcomes(a) == CYLINDER and s.episode_count(a) == 1
        # the same evaluation replaced: its old rows go, so the new set need not cover them
        s.write_episodes(a, 1, True, [{"episode": 0, "outcome": "success", "success": True}], outcomes=("success", "too_slow"))
        assert s.run_outcomes(a) == ("success", "too_slow")
        s.write_episodes(a, 1, True, [{"episode": 0, "outcome": "success", "success": True}], outcomes=OUTCOMES)
        assert s.get_run(a)["outcomes"] is None  # cgx's own set is kept as NULL


def test_export_and_import_carry_the_set_and_refuse_an_undeclared_outcome(tmp_path):
    with Store(tmp_path / "a.sqlite") as s:
        _fill(s)
        c, _ = s.register_run(**{**RUN, "task": "cylinder_push", "seed": 2, "config_hash": "cyl"})
        s.write_episodes(c, 2, True, [{"episode": 0, "outcome": "too_slow", "success": False}], outcomes=CYLINDER)
        s.export_csv(tmp_path / "csv")
    runs = (tmp_path / "csv" / "runs.csv").read_text().splitlines()
    assert runs[0].endswith(",versions,outcomes") and runs[3].endswith('"[""success"", ""too_slow"", '
                                                                       '""missed_contact"", ""fell_off""]"')
    with Store(tmp_path / "b.sqlite") as t:
        assert t.import_csv(tmp_path / "csv")["episodes"] == 12
        assert t.run_outcomes(3) == CYLINDER and t.run_outcomes(1) == OUTCOMES
        assert t.declared_outcomes([1, 3]) == list(OUTCOMES) + ["too_slow", "fell_off"]
        t.export_csv(tmp_path / "again")
    for name in ("runs.csv", "episodes.csv"):
        assert (tmp_path / "csv" / name).read_bytes() == (tmp_path / "again" / name).read_bytes()

    episodes = tmp_path / "csv" / "episodes.csv"
    text = episodes.read_text()
    lines = text.splitlines()
    bad = next(i for i, line in enumerate(lines) if line.startswith("1,2,0,success"))
    lines[bad] = lines[bad].replace("success", "fell_off", 1)  # run 1 (box_push) does not declare it
    episodes.write_text("\n".join(lines) + "\n")
    with Store(tmp_path / "c.sqlite") as t:
        with pytest.raises(CgxError, match=rf"episodes.csv, line {bad + 1}: outcome 'fell_off' of run 1 \(box_push\) "
                                           r"is not one its task declares"):
            t.import_csv(tmp_path / "csv")
        assert len(t.runs_df()) == 0 and len(t.episodes_df()) == 0  # all or nothing
    episodes.write_text(text)
    runs_csv = tmp_path / "csv" / "runs.csv"
    runs_csv.write_text(runs_csv.read_text().replace('""fell_off""', '""fell off""'))
    with Store(tmp_path / "d.sqlite") as t:
        with pytest.raises(CgxError, match=r"runs.csv, line 4: outcomes of run 3 \(cylinder_push\): 'fell off' is not "
                                           r"an outcome name"):
            t.import_csv(tmp_path / "csv")
        assert len(t.runs_df()) == 0


@pytest.mark.parametrize("names, message", [
    ((), "must be a non-empty tuple"),
    ("success", "must be a non-empty tuple"),
    (("success", "Fell-Off"), "'Fell-Off' is not an outcome name"),
    (("success", "episodes"), "'episodes' is a column of the reports"),
    (("success", "success"), "outcome 'success' is named twice"),
])
def test_an_outcome_set_is_distinct_names_by_one_rule(names, message):
    with pytest.raises(CgxError, match=message):
        outcome_set(names, "task 'x': env.outcomes")
    assert outcome_set(list(CYLINDER), "x") == CYLINDER
