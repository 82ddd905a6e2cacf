"""A task of your own, end to end: ``cylinder_push`` (cylinder_task.py, registered by the lines of
experiments.own_task.yaml) trained with ``cgx run --profile smoke``, its own outcomes in the store,
in ``cgx report fig5`` / ``table`` and through an export; and the one-line errors of a bad task."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from cgx.cli import app
from cgx.contracts import OUTCOMES
from cgx.errors import CgxError
from cgx.store import Store

import cylinder_task

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OWN = [o for o in cylinder_task.OUTCOMES if o not in OUTCOMES]  # fell_off, too_slow


def cgx(*args: str):
    return CliRunner().invoke(app, [str(a) for a in args])


def write_config(folder: Path, **task) -> Path:
    """The repo's experiments.yaml plus the snippet's task (``task`` changes its keys); one
    evaluation rule, 16 episodes, so the cylinder's outcomes all get their chance."""
    raw = yaml.safe_load((ROOT / "experiments.yaml").read_text())
    snippet = yaml.safe_load((HERE / "experiments.own_task.yaml").read_text())
    raw["tasks"]["cylinder_push"] = snippet["tasks"]["cylinder_push"] | task
    raw["evaluation"]["also_stochastic"] = False
    raw["profiles"]["smoke"]["eval_episodes"] = 16
    raw["paths"] = {"runs": str(folder / "runs"), "db": str(folder / "results.sqlite"), "reports": str(folder / "reports")}
    path = folder / "exp.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One smoke run of cylinder_push (mc+ws, seed 0) through `cgx run`: (config, store, folder)."""
    folder = tmp_path_factory.mktemp("own_task")
    cfg = write_config(folder)
    res = cgx("-c", cfg, "run", "--task", "cylinder_push", "--method", "mc+ws", "--profile", "smoke", "--seeds", "1")
    assert res.exit_code == 0, res.output
    return cfg, folder / "results.sqlite", folder


def test_cgx_status_shows_the_training_fraction_of_each_declared_outcome(trained):
    cfg, db, _ = trained
    res = cgx("-c", cfg, "status", "--db", db, "--run", 1, "--every", 2, "--json")
    assert res.exit_code == 0, res.output
    rows = json.loads(res.output)
    assert rows and {"succ", "too_slow", "miss", "fell_off"} <= set(rows[0]) and "tip" not in rows[0]
    ended = [r for r in rows if r["succ"] is not None]  # windows in which training episodes ended
    assert all(abs(sum(r[c] for c in ("succ", "too_slow", "miss", "fell_off")) - 1.0) < 1e-6 for r in ended)


def test_the_store_holds_the_tasks_own_outcomes(trained):
    _, db, _ = trained
    with Store(db) as s:
        (run,) = s.select_runs()
        eps = s.episodes_df()
        metrics = s.metrics_df()
    assert run["status"] == "finished" and json.loads(run["outcomes"]) == list(cylinder_task.OUTCOMES)
    assert len(eps) == 16 and set(eps["outcome"]) <= set(cylinder_task.OUTCOMES)
    assert set(eps["outcome"]) & set(OWN), "no episode ended in one of the task's own outcomes"
    assert "touched" in eps.columns  # a task extra, kept in extras_json
    logged = {n[len("outcome/"):] for n in metrics["name"] if n.startswith("outcome/")}
    assert logged & set(OWN) and logged <= set(cylinder_task.OUTCOMES)  # training names them through env.outcomes


def test_fig5_and_the_table_draw_the_declared_outcomes(trained):
    cfg, db, folder = trained
    out = folder / "reports"
    for name in ("fig5", "table"):
        res = cgx("-c", cfg, "report", name, "--db", db, "--out", out)
        assert res.exit_code == 0, res.output
        assert (out / f"{name}.png").stat().st_size > 0
    fig5 = pd.read_csv(out / "fig5.csv")
    # cgx's outcomes the task declares in fig5's order, then the task's own in its order; never
    # tipover or collision, which it does not declare
    assert list(dict.fromkeys(fig5["outcome"])) == ["success", "missed_contact", "too_slow", "fell_off"]
    table = pd.read_csv(out / "table.csv")
    assert {"too_slow_mean", "fell_off_mean"} <= set(table.columns) and "tipover_mean" not in table.columns
    rates = [c for c in table.columns if c.endswith("_mean") and c[:-5] in cylinder_task.OUTCOMES]
    assert table[rates].sum(axis=1).round(9).tolist() == [1.0]  # every episode in exactly one outcome
    header = (out / "table.md").read_text().splitlines()[2]
    assert "Too slow (%)" in header and "Fell off (%)" in header and "Tipover" not in header


def test_an_export_carries_the_outcome_set_and_imports_back(trained, tmp_path):
    cfg, db, _ = trained
    assert cgx("-c", cfg, "db", "export", "--db", db, "--csv", tmp_path / "csv").exit_code == 0
    runs_csv = (tmp_path / "csv" / "runs.csv").read_text()
    assert runs_csv.splitlines()[0].endswith(",versions,outcomes") and "fell_off" in runs_csv
    res = cgx("-c", cfg, "db", "import", "--db", tmp_path / "back.sqlite", "--csv", tmp_path / "csv")
    assert res.exit_code == 0, res.output
    assert cgx("-c", cfg, "db", "export", "--db", tmp_path / "back.sqlite", "--csv", tmp_path / "again").exit_code == 0
    for name in ("runs.csv", "episodes.csv"):
        assert (tmp_path / "csv" / name).read_bytes() == (tmp_path / "again" / name).read_bytes()
    res = cgx("-c", cfg, "report", "fig5", "--db", tmp_path / "back.sqlite", "--out", tmp_path / "r")
    assert res.exit_code == 0 and "fell_off" in set(pd.read_csv(tmp_path / "r" / "fig5.csv")["outcome"])


class _Liar(cylinder_task.CylinderPushEnv):
    """Declares three outcomes but reports the fourth (index 3)."""

    outcomes = cylinder_task.OUTCOMES[:3]


def test_an_env_reporting_an_undeclared_outcome_fails_before_the_store_is_written(trained):
    from cgx.experiments.evaluate import evaluate_run

    _, db, _ = trained

    def liar(task, config, num_envs, seed, **options):
        return _Liar(num_envs, seed, "cpu", cylinder_task.CylinderParams(episode_length_s=2.0))

    with Store(db) as s:
        run = s.select_runs()[0]
        before = s.episodes_df(expand_extras=False)
        with pytest.raises(CgxError, match=r"task 'cylinder_push' reported outcome 3, outside the outcomes it "
                                           r"declares \(0: success, 1: too_slow, 2: missed_contact\)"):
            evaluate_run(s, run, episodes=16, deterministic=False, env_factory=liar)
        # a name the run's task does not declare, written directly: refused whole, naming it
        with pytest.raises(CgxError, match=r"run \d+ \(cylinder_push\): outcome 'tipover' is not one its task declares"):
            s.write_episodes(run["id"], 4, False, [{"episode": 0, "outcome": "too_slow", "success": False},
                                                    {"episode": 1, "outcome": "tipover", "success": False}])
        after = s.episodes_df(expand_extras=False)
    pd.testing.assert_frame_equal(before, after)  # no sampled-action rows, the mean-action ones untouched


def test_env_check_rolls_out_a_torch_only_task_in_its_own_outcomes(tmp_path):
    cfg = write_config(tmp_path)
    res = cgx("-c", cfg, "env", "check", "cylinder_push", "--num-envs", 8, "--steps", 60, "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert list(out["outcomes"]) == list(cylinder_task.OUTCOMES) and sum(out["outcomes"].values()) > 0
    assert out["ratio"] is None  # no MuJoCo physics to compare with
    res = cgx("-c", cfg, "config")
    assert res.exit_code == 0 and "factory: cylinder_task:make_env" in res.output


@pytest.mark.parametrize("factory, reason", [
    ("no_such_module:make_env", "cannot import 'no_such_module' (ModuleNotFoundError"),
    ("cylinder_task:make_nothing", "module 'cylinder_task' has no attribute 'make_nothing'"),
    ("cylinder_task:OUTCOMES", "'OUTCOMES' is not callable"),
    ("cylinder_task.make_env", "must be 'module:attribute'"),  # the config's own check: no import at all
])
def test_a_bad_factory_path_is_one_line_and_exit_2_with_nothing_written(tmp_path, factory, reason):
    cfg = write_config(tmp_path, factory=factory)
    res = cgx("-c", cfg, "run", "--task", "cylinder_push", "--method", "mc+ws", "--profile", "smoke", "--seeds", "1")
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and f"tasks.cylinder_push.factory = {factory!r}: " in lines[0] and reason in lines[0], lines
    assert not (tmp_path / "results.sqlite").exists() and not (tmp_path / "runs").exists()


def test_an_entry_point_registers_a_task_with_no_config_line(tmp_path, monkeypatch):
    """A package's ``[project.entry-points."cgx.tasks"]`` (here a dist-info folder on the path)."""
    dist = tmp_path / "site" / "cylinder_tasks-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: cylinder-tasks\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[cgx.tasks]\ncylinder_roll = cylinder_task:make_env\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    from cgx.sim.tasks import known_tasks

    assert known_tasks()[-1] == "cylinder_roll"
    cfg = write_config(tmp_path)
    res = cgx("-c", cfg, "env", "check", "cylinder_roll", "--num-envs", 4, "--steps", 50, "--json")
    assert res.exit_code == 0, res.output
    assert list(json.loads(res.output)["outcomes"]) == list(cylinder_task.OUTCOMES)
    res = cgx("-c", cfg, "run", "--task", "cylinder_roll", "--method", "mc+ws", "--profile", "smoke", "--dry-run")
    assert res.exit_code == 0 and "cylinder_roll/mc+ws/seed0" in res.output


def test_an_unknown_task_says_how_to_register_one(tmp_path):
    res = cgx("-c", write_config(tmp_path), "run", "--task", "sofa_lift", "--profile", "smoke")
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "unknown task 'sofa_lift'" in res.stderr and "cylinder_push" in res.stderr
    assert "tasks.sofa_lift.factory" in res.stderr and not (tmp_path / "results.sqlite").exists()
