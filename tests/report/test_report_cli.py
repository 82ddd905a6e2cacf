"""`cgx report ...` end to end on synthetic stores with known rates: CSV numbers, files, messages."""

import sqlite3

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from cgx.cli import app
from report_synth import DISHWASHER_JL, MAIN, UPDATES, counts, write_sql

runner = CliRunner()
ORDER = ["PPO", "PPO+WS", "MC", "MC+WS", "MC+WS (no exp.)", "MC+WS [rawmix]"]


def report(name, db, out, *args):
    result = runner.invoke(app, ["report", name, "--db", str(db), "--out", str(out), *args])
    assert result.exit_code == 0, result.output + result.stderr
    return result


def assert_figure(out, name):
    from matplotlib.image import imread

    png = imread(out / f"{name}.png")
    assert png.shape[0] > 100 and png.shape[1] > 100
    assert png[..., :3].var() > 1e-3  # not blank
    assert (out / f"{name}.pdf").read_bytes()[:5] == b"%PDF-"
    assert (out / f"{name}.csv").stat().st_size > 0


def test_fig5_numbers_order_and_files(synth_db, tmp_path):
    out = tmp_path / "rep"
    report("fig5", synth_db, out)
    assert_figure(out, "fig5")
    df = pd.read_csv(out / "fig5.csv", keep_default_na=False, na_values=[""])
    assert set(df["task"]) == {"box_push", "chair_transport"}  # the dishwasher has its own report
    box = df[df["task"] == "box_push"]
    assert list(dict.fromkeys(box["label"])) == ORDER
    ppo = box[box["label"] == "PPO"].set_index("outcome")
    assert ppo.loc["success", "mean"] == pytest.approx(0.6)  # seeds 10/20, 12/20, 14/20
    assert ppo.loc["success", "std"] == pytest.approx(0.1)
    assert ppo.loc["missed_contact", "mean"] == pytest.approx(0.2) and ppo.loc["missed_contact", "std"] == 0
    assert ppo.loc["tipover", "mean"] == pytest.approx(0.05) and ppo.loc["tipover", "std"] == pytest.approx(0.05)
    assert ppo.loc["success", "n_seeds"] == 3 and ppo.loc["success", "episodes_per_seed"] == 20
    # collision occurred once (box, MC+WS seed 2): the outcome appears, with rate 1/60 for MC+WS
    mcws = box[box["label"] == "MC+WS"].set_index("outcome")
    assert mcws.loc["collision", "mean"] == pytest.approx(1 / 60)
    assert set(df["outcome"]) == {"success", "missed_contact", "tipover", "timeout", "collision"}
    # each group's rates sum to one
    assert np.allclose(df.groupby(["task", "label"])["mean"].sum(), 1.0)
    assert (df["profile"] == "cpu").all()


def test_fig5_without_collisions_leaves_it_out(tmp_path):
    spec = {k: v for k, v in MAIN.items() if k[0] == "chair_transport"}
    db = write_sql(tmp_path / "r.sqlite", spec, dishwasher=False)
    report("fig5", db, tmp_path / "o")
    df = pd.read_csv(tmp_path / "o" / "fig5.csv")
    assert set(df["outcome"]) == {"success", "missed_contact", "tipover", "timeout"}


def test_filters_and_variants(synth_db, tmp_path):
    out = tmp_path / "o"
    report("fig5", synth_db, out, "--task", "chair_transport", "--method", "mc+ws", "--method", "ppo",
           "--variant", "none")
    df = pd.read_csv(out / "fig5.csv")
    assert set(df["task"]) == {"chair_transport"} and list(dict.fromkeys(df["label"])) == ["PPO", "MC+WS"]
    report("fig5", synth_db, out, "--variant", "rawmix")
    df = pd.read_csv(out / "fig5.csv")
    assert set(df["label"]) == {"MC+WS [rawmix]"}


def test_table_csv_markdown_latex(synth_db, tmp_path):
    out = tmp_path / "o"
    report("table", synth_db, out)
    assert_figure(out, "table")
    df = pd.read_csv(out / "table.csv", keep_default_na=False, na_values=[""])
    ppo = df[(df["task"] == "box_push") & (df["label"] == "PPO")].iloc[0]
    assert ppo["success_mean"] == pytest.approx(0.6) and ppo["success_std"] == pytest.approx(0.1)
    assert ppo["timeout_mean"] == pytest.approx(0.15)
    # completion times 5+seed+(k%2) over an even number of successes: seed means 5.5, 6.5, 7.5
    assert ppo["completion_time_mean"] == pytest.approx(6.5) and ppo["completion_time_std"] == pytest.approx(1.0)
    noexp = df[(df["task"] == "box_push") & (df["method"] == "mc+ws-noexp")].iloc[0]
    assert np.isnan(noexp["completion_time_mean"])  # never succeeded
    md = (out / "table.md").read_text()
    assert "| Box pushing | PPO | 3 | 60.0 ± 10.0 | 20.0 ± 0.0 | 5.0 ± 5.0 | 15.0 ± 5.0 | 0.0 ± 0.0 | 6.5 ± 1.0 |" in md
    tex = (out / "table.tex").read_text()
    assert r"\toprule" in tex and r"\midrule" in tex and r"\bottomrule" in tex
    assert r"60.0 $\pm$ 10.0" in tex and r"Success (\%)" in tex
    assert "dishwasher_open" in set(df["task"])


def test_runs_one_row_per_seed_with_the_other_rule_at_the_same_checkpoint(tmp_path):
    db = write_sql(tmp_path / "r.sqlite", {("box_push", "ppo", ""): [counts(10, 4), counts(12, 4, 1)],
                                           ("box_push", "mc+ws", ""): [counts(18, 0, 1)]},
                   dishwasher=False, metrics=False)
    conn = sqlite3.connect(db)
    conn.executemany("UPDATE runs SET train_seconds = ? WHERE id = ?", [(600.0, 1), (900.0, 2), (1500.0, 3)])
    # sampled actions: run 1 at its evaluated checkpoint (15 of 20 succeed); run 2 only at an
    # older checkpoint, which is not the one its mean-action row reports
    conn.executemany("INSERT INTO episodes VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                     [(1, UPDATES, i, "success" if i < 15 else "timeout", int(i < 15), 3.0 if i < 15 else None,
                       0.0, 0.0, 1.0, 0, "{}") for i in range(20)]
                     + [(2, 2, i, "success", 1, 3.0, 0.0, 0.0, 1.0, 0, "{}") for i in range(20)])
    conn.commit()
    conn.close()
    out = tmp_path / "o"
    report("runs", db, out)
    df = pd.read_csv(out / "runs.csv", keep_default_na=False, na_values=[""])
    assert list(zip(df["label"], df["seed"], df["run_id"])) == [("PPO", 0, 1), ("PPO", 1, 2), ("MC+WS", 0, 3)]
    assert list(df["success"]) == pytest.approx([0.5, 0.6, 0.9]) and list(df["tipover"]) == pytest.approx([0, 0.05, 0.05])
    assert list(df["train_min"]) == pytest.approx([10.0, 15.0, 25.0]) and (df["checkpoint"] == UPDATES).all()
    assert df["sampled_success"].iloc[0] == pytest.approx(0.75) and df["sampled_success"].iloc[1:].isna().all()
    assert list(df["sampled_episodes"]) == [20, 0, 0] and (df["episodes"] == 20).all()
    md = (out / "runs.md").read_text()
    assert "3 runs, 50.0 min of training" in md
    assert "| Box pushing | PPO | 0 | 1 | 10/10 | 10.0 | 50.0 | 20.0 | 0.0 | 30.0 | 0.0 | 5.5 | 75.0 |" in md
    # --stochastic: the sampled episodes lead, and the mean action is the other rule
    report("runs", db, out, "--stochastic")
    df = pd.read_csv(out / "runs.csv")
    assert list(df["run_id"]) == [1, 2] and df["success"].iloc[0] == pytest.approx(0.75)
    assert df["mean_action_success"].iloc[0] == pytest.approx(0.5) and np.isnan(df["mean_action_success"].iloc[1])
    # --checkpoint: the runs without episodes there are named, not dropped in silence
    r = report("runs", db, out, "--stochastic", "--checkpoint", "2")
    assert list(pd.read_csv(out / "runs.csv")["run_id"]) == [2]
    assert "at checkpoint 2 are left out: 1" in " ".join(r.output.split())


def test_curves_mean_and_std_over_seeds(synth_db, tmp_path):
    out = tmp_path / "o"
    report("curves", synth_db, out)
    assert_figure(out, "curves")
    df = pd.read_csv(out / "curves.csv", keep_default_na=False, na_values=[""])
    s = df[(df["task"] == "box_push") & (df["label"] == "PPO") & (df["metric"] == "success_rate")].sort_values("update")
    assert list(s["update"]) == list(range(UPDATES))
    # 0.05 u + 0.02 seed for seeds 0..2: mean 0.05 u + 0.02, std 0.02; x = samples = (u+1) 128
    assert np.allclose(s["mean"], 0.05 * s["update"] + 0.02)
    assert np.allclose(s["std"], 0.02)
    assert np.allclose(s["x"], (s["update"] + 1) * 128) and (s["x_is"] == "samples").all()
    # the episode return where the trainer logged it (task), else the per-step group reward
    assert set(df["metric"]) == {"success_rate", "log/Episode_Group/task", "reward/exploration", "reward/regularisation"}
    ret = df[(df["task"] == "box_push") & (df["label"] == "MC") & (df["metric"] == "log/Episode_Group/task")]
    assert np.allclose(ret["mean"], 10.0 * ret["update"] + 1.0) and np.allclose(ret["std"], 1.0)


def test_curves_leave_out_an_unfinished_run(tmp_path):
    """A run still training (or carried to another machine) would pull the mean of the updates it
    has reached; the curves show the finished runs and name the one left out."""
    db = write_sql(tmp_path / "r.sqlite", {("box_push", "ppo", ""): [counts(10), counts(10)]}, dishwasher=False)
    conn = sqlite3.connect(db)
    rid = conn.execute("INSERT INTO runs (task, method, variant, seed, profile, config_json, config_hash, status,"
                       " updates, total_updates) VALUES ('box_push', 'ppo', '', 2, 'cpu', '{}', 'h2', 'running',"
                       " 2, ?)", (UPDATES,)).lastrowid
    conn.executemany("INSERT INTO metrics VALUES (?,?,?,?)",
                     [(rid, u, k, 9.0) for u in range(2) for k in ("success_rate", "samples")])
    conn.commit()
    conn.close()
    out = tmp_path / "o"
    r = report("curves", db, out)
    df = pd.read_csv(out / "curves.csv")
    s = df[df["metric"] == "success_rate"].sort_values("update")
    assert np.allclose(s["mean"], 0.05 * s["update"] + 0.01) and (s["n_seeds"] == 2).all()  # seeds 0-1 only
    assert f"left out of the curves: {rid}" in " ".join(r.output.split())


def test_schedule_from_metrics(synth_db, tmp_path):
    out = tmp_path / "o"
    report("schedule", synth_db, out)
    assert_figure(out, "schedule")
    df = pd.read_csv(out / "schedule.csv", keep_default_na=False)
    assert (df["source"] == "metrics").all()
    ex = df[(df["label"] == "MC+WS") & (df["group"] == "exploration")].sort_values("update")
    assert ex["weight"].iloc[0] == pytest.approx(0.1) and ex["weight"].iloc[-1] == pytest.approx(0.01)
    assert list(dict.fromkeys(df["label"])) == ORDER


def test_schedule_from_presets_matches_group_weights(tmp_path):
    methods = pytest.importorskip("cgx.rl.methods")
    out = tmp_path / "o"
    result = runner.invoke(app, ["report", "schedule", "--presets", "--updates", "100", "--out", str(out),
                                 "--method", "mc+ws", "--method", "ppo"])
    assert result.exit_code == 0, result.output + result.stderr
    df = pd.read_csv(out / "schedule.csv")
    assert (df["source"] == "cgx.rl.methods.group_weights").all()
    for (m, u), g in df.groupby(["method", "update"]):
        assert list(g.sort_values("group", key=lambda c: c.map({"task": 0, "exploration": 1, "regularisation": 2}))[
            "weight"]) == pytest.approx(methods.group_weights(m, int(u), 100))


def test_schedule_csv_keeps_the_knots_and_interpolates_back_to_every_update(tmp_path):
    from cgx.report.reports import _schedule_knots

    u = np.arange(0, 101)
    ramp = np.interp(u, [0, 30, 60, 100], [0.1, 0.1, 0.75, 0.75])  # flat, linear, flat
    data = pd.DataFrame({"method": "mc+ws", "variant": "", "group": "task", "update": u, "weight": ramp})
    keep = _schedule_knots(data)
    assert list(u[keep]) == [0, 30, 60, 100]
    assert np.allclose(np.interp(u, u[keep], ramp[keep]), ramp)


def test_dishwasher_relative_change(synth_db, tmp_path):
    out = tmp_path / "o"
    report("dishwasher", synth_db, out)
    assert_figure(out, "dishwasher")
    df = pd.read_csv(out / "dishwasher.csv").set_index("method")
    assert df.loc["ppo", "mean"] == pytest.approx(0.25)
    assert df.loc["ppo", "std"] == pytest.approx(np.std(DISHWASHER_JL["ppo"], ddof=1))
    assert df.loc["mc+ws", "rel_change_vs_ppo"] == pytest.approx(0.10 / 0.25 - 1)  # -60 %
    assert df.loc["ppo", "rel_change_vs_ppo"] == pytest.approx(0.0)
    for method, fracs in DISHWASHER_JL.items():  # each seed's value, in seed order, for the figure's dots
        assert df.loc[method, "seeds"] == " ".join(str(s) for s in range(len(fracs)))
        assert [float(v) for v in df.loc[method, "seed_values"].split()] == pytest.approx(fracs)
    assert (df["success_mean"] == 1.0).all() and (df["limit_metric"] == "joint_limit_fraction").all()
    assert df["door_angle_mean"].isna().all()  # episodes recorded before the door angle was


def test_stats_iqm_and_probability_of_improvement(synth_db, tmp_path):
    out = tmp_path / "o"
    report("stats", synth_db, out, "--reps", "2000")
    assert_figure(out, "stats")
    df = pd.read_csv(out / "stats.csv", keep_default_na=False)
    iqm = df[df["kind"] == "iqm"].set_index("label")
    # PPO's per-seed success: box .5 .6 .7, chair .4 .5 .3 -> pooled, cut 1 each end: mean(.4 .5 .5 .6)
    assert iqm.loc["PPO", "estimate"] == pytest.approx(0.5)
    assert iqm.loc["PPO", "tasks"] == "box_push chair_transport"  # the dishwasher lacks methods: left out
    assert (iqm["ci_low"] <= iqm["estimate"]).all() and (iqm["estimate"] <= iqm["ci_high"]).all()
    poi = df[df["kind"] == "poi"].set_index("other")
    assert (poi["label"] == "MC+WS").all()
    for baseline in ["PPO", "PPO+WS", "MC", "MC+WS (no exp.)"]:
        assert poi.loc[baseline, "estimate"] == 1.0  # every MC+WS seed beats every baseline seed
    # box: MC+WS .9 .95 .9 vs rawmix .8 .85 .9 -> 8/9 of pairs; chair: all pairs -> mean 17/18
    assert poi.loc["MC+WS [rawmix]", "estimate"] == pytest.approx(17 / 18)


def test_stats_identical_methods_give_one_half(tmp_path):
    same = [counts(10, 2), counts(14, 1), counts(17)]
    spec = {("box_push", "mc+ws", ""): same, ("box_push", "mc", ""): same}
    db = write_sql(tmp_path / "r.sqlite", spec, dishwasher=False, metrics=False)
    report("stats", db, tmp_path / "o", "--reps", "1000")
    df = pd.read_csv(tmp_path / "o" / "stats.csv", keep_default_na=False)
    poi = df[df["kind"] == "poi"].iloc[0]
    assert poi["other"] == "MC" and poi["estimate"] == 0.5 and poi["ci_low"] < 0.5 < poi["ci_high"]


def test_stats_compare_an_ablations_mc_ws_with_the_same_ablations_baselines(tmp_path):
    good, bad = [counts(18), counts(19), counts(17)], [counts(6), counts(8), counts(7)]
    spec = {("box_push", "mc+ws", "led"): good, ("box_push", "ppo", "led"): bad, ("box_push", "mc", "led"): bad}
    db = write_sql(tmp_path / "r.sqlite", spec, dishwasher=False, metrics=False)
    report("stats", db, tmp_path / "o", "--reps", "1000", "--variant", "led")
    df = pd.read_csv(tmp_path / "o" / "stats.csv", keep_default_na=False)
    poi = df[df["kind"] == "poi"].set_index("other")
    assert sorted(poi.index) == ["MC [led]", "PPO [led]"] and (poi["label"] == "MC+WS [led]").all()
    assert (poi["estimate"] == 1.0).all()


def test_a_method_can_come_from_its_own_variant(tmp_path):
    """--variant METHOD=VARIANT: a scalar-critic baseline from the setting it shares with the
    multi-critic ablation, the rest from the ablation; stats then compare MC+WS with every group."""
    good, mid, bad = [counts(18), counts(19), counts(17)], [counts(12), counts(13), counts(11)], [counts(6), counts(8), counts(7)]
    spec = {("chair_transport", "mc+ws", "nofb"): good, ("chair_transport", "mc", "nofb"): bad,
            ("chair_transport", "ppo", "nofb"): mid,  # not wanted: ppo comes from "base"
            ("chair_transport", "mc+ws", "base"): bad, ("chair_transport", "ppo", "base"): bad,
            ("chair_transport", "ppo", ""): mid}
    db = write_sql(tmp_path / "r.sqlite", spec, dishwasher=False, metrics=False)
    out = tmp_path / "o"
    report("fig5", db, out, "--variant", "nofb", "--variant", "ppo=base")
    df = pd.read_csv(out / "fig5.csv")
    assert list(dict.fromkeys(df["label"])) == ["PPO [base]", "MC [nofb]", "MC+WS [nofb]"]
    assert df[(df["label"] == "PPO [base]") & (df["outcome"] == "success")]["mean"].item() == pytest.approx(0.35)
    report("stats", db, out, "--reps", "500", "--variant", "nofb", "--variant", "ppo=base")
    st = pd.read_csv(out / "stats.csv", keep_default_na=False)
    poi = st[st["kind"] == "poi"].set_index("other")
    assert sorted(poi.index) == ["MC [nofb]", "PPO [base]"] and (poi["label"] == "MC+WS [nofb]").all()
    # a method's own choice alone leaves the other methods at every variant; "none" is the plain run
    report("fig5", db, out, "--method", "ppo", "--variant", "ppo=none")
    assert set(pd.read_csv(out / "fig5.csv")["label"]) == {"PPO"}
    r = runner.invoke(app, ["report", "fig5", "--db", str(db), "--out", str(out), "--method", "mc", "--variant", "mc=base"])
    assert r.exit_code == 2 and "--variant mc=base" in " ".join(r.stderr.split())


def test_stats_leave_out_groups_that_lack_the_shared_task(tmp_path):
    good, bad = [counts(18), counts(19), counts(17)], [counts(6), counts(8), counts(7)]
    spec = {("box_push", "mc+ws", ""): good, ("box_push", "ppo", ""): bad, ("chair_transport", "mc+ws", "sharp"): bad}
    db = write_sql(tmp_path / "r.sqlite", spec, dishwasher=False, metrics=False)
    r = report("stats", db, tmp_path / "o", "--reps", "500")
    assert "groups without box_push runs are left out: MC+WS [sharp]" in " ".join(r.output.split())
    df = pd.read_csv(tmp_path / "o" / "stats.csv", keep_default_na=False)
    assert sorted(df[df["kind"] == "iqm"]["label"]) == ["MC+WS", "PPO"]
    assert list(df[df["kind"] == "poi"]["other"]) == ["PPO"] and (df["tasks"] == "box_push").all()


def test_newest_run_per_seed_and_last_checkpoint_count(tmp_path):
    db = write_sql(tmp_path / "r.sqlite", {("box_push", "ppo", ""): [counts(10), counts(10)]}, dishwasher=False)
    conn = sqlite3.connect(db)
    # an earlier checkpoint of run 1 with all successes: ignored by default, chosen by --checkpoint
    conn.executemany("INSERT INTO episodes VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                     [(1, 2, i, "success", 1, 3.0, 0.0, 0.0, 1.0, 1, "{}") for i in range(20)])
    # a re-run of seed 1 under a new config hash (newer id): it replaces the old seed-1 run
    conn.execute("INSERT INTO runs (task, method, variant, seed, profile, config_json, config_hash, status)"
                 " VALUES ('box_push','ppo','',1,'cpu','{}','new','finished')")
    rid = conn.execute("SELECT max(id) FROM runs").fetchone()[0]
    conn.executemany("INSERT INTO episodes VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                     [(rid, 10, i, "success" if i < 20 else "timeout", int(i < 20), 3.0 if i < 20 else None,
                       0.0, 0.0, 1.0, 1, "{}") for i in range(40)])
    conn.commit()
    conn.close()
    out = tmp_path / "o"
    report("fig5", db, out)
    s = pd.read_csv(out / "fig5.csv").set_index("outcome").loc["success"]
    assert s["mean"] == pytest.approx(0.5) and s["n_seeds"] == 2 and s["episodes_per_seed"] == 30  # (0.5, 0.5)
    report("fig5", db, out, "--checkpoint", "2")
    s = pd.read_csv(out / "fig5.csv").set_index("outcome").loc["success"]
    assert s["mean"] == 1.0 and s["n_seeds"] == 1


@pytest.mark.parametrize("name", ["fig5", "table", "runs", "curves", "stats", "dishwasher", "schedule"])
def test_missing_store_is_one_line_exit_2(tmp_path, name):
    result = runner.invoke(app, ["report", name, "--db", str(tmp_path / "none.sqlite"), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "no results store" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_empty_store_and_unmatched_selection(tmp_path):
    empty = write_sql(tmp_path / "empty.sqlite", {}, dishwasher=False)
    result = runner.invoke(app, ["report", "fig5", "--db", str(empty), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "holds no runs" in result.stderr
    assert "Traceback" not in result.output + result.stderr
    db = write_sql(tmp_path / "r.sqlite", {("box_push", "ppo", ""): [counts(10)]}, dishwasher=False, metrics=False)
    result = runner.invoke(app, ["report", "table", "--db", str(db), "--task", "chair_transport"])
    assert result.exit_code == 2 and "no runs" in result.stderr and "box_push" in result.stderr
    result = runner.invoke(app, ["report", "curves", "--db", str(db)])
    assert result.exit_code == 2 and "training metrics" in result.stderr
    result = runner.invoke(app, ["report", "dishwasher", "--db", str(db)])
    assert result.exit_code == 2 and "dishwasher_open" in result.stderr
    junk = tmp_path / "junk.sqlite"
    junk.write_text("not a database")
    result = runner.invoke(app, ["report", "fig5", "--db", str(junk)])
    assert result.exit_code == 2 and "junk.sqlite" in result.stderr


def test_mixed_profiles_ask_for_profile(tmp_path):
    db = write_sql(tmp_path / "r.sqlite", {("box_push", "ppo", ""): [counts(10)]}, dishwasher=False, metrics=False)
    conn = sqlite3.connect(db)
    conn.execute("INSERT INTO runs (task, method, variant, seed, profile, config_json, config_hash, status)"
                 " VALUES ('box_push','ppo','',0,'smoke','{}','s','finished')")
    conn.executemany("INSERT INTO episodes VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                     [(2, 1, i, "timeout", 0, None, 1.0, 0.0, 1.0, 1, "{}") for i in range(4)])
    conn.commit()
    conn.close()
    result = runner.invoke(app, ["report", "fig5", "--db", str(db), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "--profile" in result.stderr
    report("fig5", db, tmp_path / "o", "--profile", "smoke")
    s = pd.read_csv(tmp_path / "o" / "fig5.csv").set_index("outcome")
    assert s.loc["timeout", "mean"] == 1.0 and (s["profile"] == "smoke").all()


def test_report_all(sql_db, tmp_path):
    """With a selection of runs given (here every task), `all` makes every report for those runs;
    without, the named selections of experiments.yaml (test_report_selections.py)."""
    out = tmp_path / "o"
    report("all", sql_db, out, "--task", "box_push", "--task", "chair_transport", "--task", "dishwasher_open")
    for name in ["fig5", "table", "curves", "stats", "dishwasher", "schedule"]:
        assert (out / f"{name}.png").exists()
    assert (out / "runs.md").exists() and (out / "runs.csv").exists()  # a list: no figure


def test_write_leaves_nothing_half_written(tmp_path):
    from cgx.report.reports import Report, write

    class Broken:
        def savefig(self, *a, **k):
            raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        write(Report("fig5", pd.DataFrame({"a": [1]}), Broken()), tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_goals_figure_and_rollout_guard(tmp_path):
    from cgx.report import figures
    from cgx.play.goals import goal_rollout
    from cgx.report.reports import Report, write

    goals = np.array([[1.5, 0.0], [0.0, 1.5], [-1.5, 0.0], [0.0, -1.5]])
    rows = []
    for g, (gx, gy) in enumerate(goals):
        for s in range(20):
            f = s / 19
            rows.append({"goal": g, "step": s, "object_x": 0.9 * f * gx, "object_y": 0.9 * f * gy,
                         "base_x": -1.2 + f * (gx - 1.2) * 0.8, "base_y": 0.8 * f * gy,
                         "outcome": "success" if g % 2 == 0 else "timeout"})
    paths = pd.DataFrame(rows)
    fig = figures.goals(paths, goals, (-1.2, 0.0, 0.0), 0.2, "synthetic")
    write(Report("goals", paths, fig), tmp_path)
    assert_figure(tmp_path, "goals")

    from cgx.sim.tasks.toy_push import make_env

    with pytest.raises(Exception, match="reset_with"):
        goal_rollout(make_env(None, num_envs=2, seed=0), None, goals[:2], (-1.2, 0.0, 0.0))


def test_goals_report_without_runs_is_one_line(tmp_path):
    db = write_sql(tmp_path / "r.sqlite", {("box_push", "ppo", ""): [counts(10)]}, dishwasher=False, metrics=False)
    r = runner.invoke(app, ["report", "goals", "--db", str(db), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "no runs" in r.stderr and "mc+ws" in r.stderr


def test_a_skipped_report_names_variants_in_brackets(tmp_path):
    db = write_sql(tmp_path / "r.sqlite", {("box_push", "mc+ws", "exploration-led"): [counts(10)]}, dishwasher=False)
    r = runner.invoke(app, ["report", "all", "--db", str(db), "--out", str(tmp_path / "o"), "--method", "mc+ws"])
    assert r.exit_code == 0 and "skipped dishwasher" in r.stderr
    assert "mc+ws [exploration-led]" in r.stderr  # text, not rich markup


def test_schedule_falls_back_to_presets_for_stored_runs(tmp_path):
    methods = pytest.importorskip("cgx.rl.methods")
    db = write_sql(tmp_path / "r.sqlite", {("box_push", "mc+ws", ""): [counts(10)], ("box_push", "ppo", ""): [counts(5)]},
                   dishwasher=False, metrics=False)
    r = report("schedule", db, tmp_path / "o")
    assert "presets" in r.stderr
    df = pd.read_csv(tmp_path / "o" / "schedule.csv")
    assert set(df["method"]) == {"mc+ws", "ppo"} and df["update"].max() == UPDATES  # the runs' total_updates
    last = df[(df["method"] == "mc+ws") & (df["update"] == UPDATES)].set_index("group")["weight"]
    assert list(last[["task", "exploration", "regularisation"]]) == pytest.approx(methods.group_weights("mc+ws", UPDATES, UPDATES))


def test_stats_ci_contains_the_true_value_on_a_large_store(tmp_path):
    # 80 seeds a method, each seed's successes ~ Binomial(20, p): per-seed rates are symmetric about
    # p (p = 0.5 exactly symmetric), so the population IQM is p.
    rng = np.random.default_rng(11)
    spec = {("box_push", "mc+ws", ""): [counts(int(k)) for k in rng.binomial(20, 0.5, size=80)],
            ("box_push", "ppo", ""): [counts(int(k)) for k in rng.binomial(20, 0.5, size=80)]}
    db = write_sql(tmp_path / "r.sqlite", spec, dishwasher=False, metrics=False)
    report("stats", db, tmp_path / "o", "--reps", "4000")
    df = pd.read_csv(tmp_path / "o" / "stats.csv", keep_default_na=False)
    for _, r in df[df["kind"] == "iqm"].iterrows():
        assert r["ci_low"] < 0.5 < r["ci_high"] and r["ci_high"] - r["ci_low"] < 0.1 and r["n_runs"] == 80
    poi = df[df["kind"] == "poi"].iloc[0]
    assert poi["ci_low"] < 0.5 < poi["ci_high"]  # same distribution: no improvement


def test_groups_sort_plain_methods_first_then_each_variant_as_a_block():
    from cgx.store.reader import group_key

    groups = [("mc+ws", "b"), ("ppo", "b"), ("mc+ws", "a"), ("mc+ws", ""), ("ppo", ""), ("ppo+ws", "b")]
    assert sorted(groups, key=lambda g: group_key(*g)) == [
        ("ppo", ""), ("mc+ws", ""), ("mc+ws", "a"), ("ppo", "b"), ("ppo+ws", "b"), ("mc+ws", "b")]


def test_a_thin_export_imports_to_the_same_curves_and_schedule(tmp_path):
    """`cgx db export --for-reports` keeps a fraction of the metrics; a store imported from it gives the
    curves and schedule the whole store gives (500 updates: the curves are decimated every 3rd). As
    in training, no episode ends in the first updates, so the plotted metrics start at update 3 while
    `samples` starts at 1: the curves keep each run's own grid, not one of the plotted updates."""
    from cgx.store import Store

    full = tmp_path / "full.sqlite"
    with Store(full) as s:
        for seed in (0, 1):
            rid, _ = s.register_run(task="box_push", method="mc+ws", variant="", seed=seed, profile="cpu",
                                    config={}, config_hash="h", total_updates=500, run_dir="r")
            s.start_run(rid, git_commit=None, git_dirty=None)
            for u in range(1, 501):
                w = min(1.0, max(0.0, (u - 100) / 200))
                vals = {"success_rate": (u * (seed + 3)) % 7 / 7, "samples": 1024.0 * u, "loss/value": 1.0 / u,
                        "log/Episode_Group/task": float(u + seed), "reward/exploration": 0.1 * seed,
                        "weight/task": 0.1 + 0.65 * w, "weight/exploration": 0.75 - 0.74 * w,
                        "loss/adv_std/task": 2.0 / u, "log/Metrics/ee_target_distance": 3.0 - u / 250}
                if u < 3:
                    del vals["success_rate"], vals["log/Episode_Group/task"], vals["reward/exploration"]
                s.record_update(rid, u, vals, samples=1024 * u, samples_per_s=1.0, train_seconds=float(u))
            s.finish_run(rid)
    exp = runner.invoke(app, ["db", "export", "--db", str(full), "--csv", str(tmp_path / "thin"), "--for-reports"])
    assert exp.exit_code == 0, exp.output
    thin = pd.read_csv(tmp_path / "thin" / "metrics.csv")
    assert len(thin) < 0.65 * 2 * 500 * 9 and "loss/value" not in set(thin["name"])
    assert (thin["name"] == "success_rate").sum() < 0.5 * 2 * 500  # curve metrics thinned
    assert (thin["name"] == "loss/adv_std/task").sum() == 2 * 500  # every head spread is kept (head_say.py)
    imp = runner.invoke(app, ["db", "import", "--csv", str(tmp_path / "thin"), "--db", str(tmp_path / "thin.sqlite")])
    assert imp.exit_code == 0, imp.output
    for name in ("curves", "schedule"):
        for db in ("full", "thin"):
            res = runner.invoke(app, ["report", name, "--db", str(tmp_path / f"{db}.sqlite"),
                                      "--out", str(tmp_path / f"{db}-out")])
            assert res.exit_code == 0, res.output
        a = pd.read_csv(tmp_path / "full-out" / f"{name}.csv")
        b = pd.read_csv(tmp_path / "thin-out" / f"{name}.csv")
        assert len(a) >= 8 and a.equals(b), name  # schedule: 4 knots a group
    for db in ("full", "thin"):  # one run's course bins every update of the metrics it reads
        res = runner.invoke(app, ["report", "course", "--run", "2", "--db", str(tmp_path / f"{db}.sqlite"),
                                  "--out", str(tmp_path / f"{db}-course")])
        assert res.exit_code == 0, res.output
    a, b = (pd.read_csv(tmp_path / f"{db}-course" / "course.csv") for db in ("full", "thin"))
    assert (a["series"] == "ee_target_distance").sum() == 5 and a.equals(b)


def test_dishwasher_panels_share_the_figure_width():
    """The heading is the figure's: drawn inside the first panel it widened that panel's column in
    tight_layout and squeezed the three panels to a fraction of the figure."""
    from cgx.report import figures

    data = pd.DataFrame({"method": ["ppo", "mc+ws"], "variant": ["d", "d"], "label": ["PPO", "MC+WS"],
                         "success_mean": [0.95, 0.99], "success_std": [0.02, 0.01],
                         "door_angle_mean": [88.0, 88.5], "door_angle_std": [1.0, 0.5],
                         "mean": [0.86, 0.09], "std": [0.05, 0.02], "rel_change_vs_ppo": [0.0, -0.9],
                         "limit_metric": ["steps_near_limit"] * 2})
    fig = figures.dishwasher(data, "profile cpu · 3 seeds · 200 episodes/seed · mean action")
    fig.canvas.draw()
    widths = [ax.get_position().width for ax in fig.axes]
    assert len(widths) == 3 and min(widths) > 0.2, widths
