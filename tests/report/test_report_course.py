"""`cgx report course`: one run's evaluated checkpoints, binned training metrics and planned schedule."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from cgx.cli import app
from cgx.report.course import planned_weights
from cgx.report.figures import bar_widths
from report_synth import SCHEMA

runner = CliRunner()
TOTAL = 300
SCHEDULES = {
    "task": {"kind": "constant", "value": 0.75},
    "exploration": {"kind": "linear", "from": 0.1, "to": 0.01, "start": 1 / 3, "end": 2 / 3, "unit": "fraction"},
    "regularisation": {"kind": "linear", "from": 0.15, "to": 0.24, "start": 100, "end": 200, "unit": "updates"},
}
# checkpoint -> outcome counts of its 10 evaluation episodes (mean action)
EVAL = {100: {"missed_contact": 8, "collision": 2}, 200: {"success": 3, "missed_contact": 7},
        300: {"success": 6, "tipover": 1, "timeout": 3}}


def _weight(spec: dict, u: int) -> float:
    if spec["kind"] == "constant":
        return spec["value"]
    scale = TOTAL if spec["unit"] == "fraction" else 1
    s, e = spec["start"] * scale, spec["end"] * scale
    return spec["from"] + float(np.clip((u - s) / (e - s), 0, 1)) * (spec["to"] - spec["from"])


def _store(path, updates=TOTAL):
    con = sqlite3.connect(path)
    for sql in SCHEMA:
        con.execute(sql)
    cfg = {"train_cfg": {"algorithm": {"group_schedules": SCHEDULES}}}
    con.execute("INSERT INTO runs (id, task, method, variant, seed, profile, config_json, config_hash, status, "
                "updates, total_updates) VALUES (7, 'box_push', 'mc+ws', 'long', 0, 'cpu', ?, 'h', 'running', ?, ?)",
                (json.dumps(cfg), updates, TOTAL))
    rows = []
    for u in range(1, updates + 1):
        rows.append((7, u, "log/Metrics/ee_target_distance", 3.0 - u / 100))
        rows += [(7, u, f"loss/adv_std/{g}", 0.1 * (k + 1)) for k, g in enumerate(SCHEDULES)]
        rows += [(7, u, f"weight/{g}", _weight(s, u)) for g, s in SCHEDULES.items()]
    con.executemany('INSERT INTO metrics VALUES (?, ?, ?, ?)', rows)
    ep = []
    for ck, mix in EVAL.items():
        if ck > updates:
            continue
        k = 0
        for outcome, n in mix.items():
            for _ in range(n):
                ep.append((7, ck, k, outcome, int(outcome == "success"), None, 0.5, 1.0, 0.1, 1, "{}"))
                k += 1
    con.executemany("INSERT INTO episodes VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", ep)
    con.commit()
    con.close()
    return path


def test_course_csv_holds_checkpoint_mixes_bin_means_and_the_planned_knots(tmp_path):
    db = _store(tmp_path / "r.sqlite")
    r = runner.invoke(app, ["report", "course", "--run", "7", "--db", str(db), "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output + r.stderr
    d = pd.read_csv(tmp_path / "o" / "course.csv")
    val = lambda series, u: float(d[(d["series"] == series) & (d["update"] == u)]["value"].iloc[0])  # noqa: E731
    assert val("eval/success", 200) == 0.3 and val("eval/success", 300) == 0.6
    assert val("eval/collision", 100) == 0.2 and val("episodes", 300) == 10
    # per checkpoint the outcome fractions add up to one
    ev = d[d["series"].str.startswith("eval/")].groupby("update")["value"].sum()
    assert np.allclose(ev.to_numpy(), 1.0)
    # 100-update bins of 3 - u / 100: the mean of updates 101..200 is 3 - 1.505
    assert np.isclose(val("ee_target_distance", 200), 3 - 1.505)
    assert np.isclose(val("adv_std/exploration", 300), 0.2)
    assert np.isclose(val("weight/exploration", 100), np.mean([_weight(SCHEDULES["exploration"], u) for u in range(1, 101)]))
    # the plan: fractions resolved against the run's total updates, update counts as they are
    assert val("planned/exploration", 100) == 0.1 and val("planned/exploration", 200) == 0.01
    assert val("planned/regularisation", 200) == 0.24 and val("planned/task", TOTAL) == 0.75
    from matplotlib.image import imread

    assert imread(tmp_path / "o" / "course.png")[..., :3].var() > 1e-3


def test_course_of_an_unevaluated_run_draws_the_metrics_and_says_how_to_evaluate(tmp_path):
    db = _store(tmp_path / "r.sqlite", updates=60)
    r = runner.invoke(app, ["report", "course", "--run", "7", "--db", str(db), "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output + r.stderr
    assert "cgx eval --run 7 --checkpoint" in " ".join(r.stderr.split())
    d = pd.read_csv(tmp_path / "o" / "course.csv")
    assert not d["series"].str.startswith("eval/").any() and int(d["update"].max()) == TOTAL  # the plan's end


def test_course_of_a_missing_run_is_one_line_exit_2(tmp_path):
    db = _store(tmp_path / "r.sqlite")
    r = runner.invoke(app, ["report", "course", "--run", "99", "--db", str(db), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "no run 99" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_planned_weights_without_schedules_is_empty():
    assert planned_weights({}, 100).empty
    knots = planned_weights({"train_cfg": {"algorithm": {"group_schedules": {"task": SCHEDULES["task"]}}}}, 100)
    assert knots["update"].tolist() == [0, 100] and knots["value"].tolist() == [0.75, 0.75]


def test_bar_widths_follow_each_checkpoints_nearest_neighbour():
    # 2049 is where a run stopped and resumed: its pair is thin, the bars at 1000 and 3000 are not
    np.testing.assert_allclose(bar_widths(np.array([1000, 2000, 2049, 3000]), 100.0), [600.0, 29.4, 29.4, 570.6])
    np.testing.assert_allclose(bar_widths(np.array([500]), 100.0), [60.0])
