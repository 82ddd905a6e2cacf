"""A MuJoCo task of one's own declared as data (``tasks.<name>.spec``): an imported mesh, a
TaskSpec function, `cgx config --task`, `cgx run --profile smoke` into the store, and one-line
errors for a spec path that does not import or returns something else."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import trimesh
import yaml
from typer.testing import CliRunner

from cgx.cli import app
from cgx.contracts import OUTCOMES
from cgx.store import Store

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def cgx(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """(write_config, folder): a cylinder mesh imported as set ``cylinders``; write_config(**task)
    writes the repo's experiments.yaml with task ``cylinder_mj`` (its keys changed by ``task``)."""
    folder = tmp_path_factory.mktemp("declared")
    trimesh.creation.cylinder(radius=0.2, height=0.4, sections=24).export(folder / "cyl.stl")
    res = cgx("assets", "import", folder / "cyl.stl", "--set", "cylinders", "--out", folder / "assets", "--kind", "box",
              "--height", "0.4", "--mass", "1.5")
    assert res.exit_code == 0, res.output

    def write_config(**task) -> Path:
        raw = yaml.safe_load((ROOT / "experiments.yaml").read_text())
        raw["tasks"]["cylinder_mj"] = {"sets": ["cylinders"], "spec": "declared_cylinder:task_spec"} | task
        raw["assets"]["out"] = str(folder / "assets")
        raw["evaluation"]["also_stochastic"] = False
        raw["paths"] = {"runs": str(folder / "runs"), "db": str(folder / "results.sqlite"),
                        "reports": str(folder / "reports")}
        path = folder / "exp.yaml"
        path.write_text(yaml.safe_dump(raw, sort_keys=False))
        return path

    return write_config, folder


def test_cgx_config_prints_the_declared_task_with_its_changes(setup):
    write_config, _ = setup
    cfg = write_config(rewards={"hook_height": {"weight": 0.0}})
    res = cgx("-c", cfg, "config", "--task", "cylinder_mj", "--json")
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["rewards"]["object_velocity_to_goal"]["params"] == {"max_speed": 0.5}  # the spec's own
    assert data["rewards"]["hook_height"]["active"] is False  # the config's change on top
    assert data["events"]["reset_object"]["params"]["goal_radius"] == 1.0  # the spec's, not a default's
    assert data["sim"]["episode_length_s"] == 4.0


def test_a_declared_task_trains_into_the_store(setup):
    write_config, folder = setup
    cfg = write_config()
    res = cgx("-c", cfg, "run", "--task", "cylinder_mj", "--method", "ppo", "--profile", "smoke", "--seeds", "1")
    assert res.exit_code == 0, res.output
    with Store(folder / "results.sqlite", readonly=True) as store:
        (run,) = store.select_runs()
        ep = store.episodes_df(deterministic=True)
    assert run["task"] == "cylinder_mj" and run["status"] == "finished"
    assert len(ep) == 4 and set(ep["outcome"]) <= set(OUTCOMES)
    assert (ep["final_distance"] < 1.0 + 0.3).all()  # goals within the spec's 1 m disk (plus a small push)


@pytest.mark.parametrize("path, needle", [
    ("declared_cylinder:no_such", "has no attribute 'no_such'"),
    ("no_such_module:task_spec", "cannot import 'no_such_module'"),
    ("declared_cylinder:not_a_spec", "returned dict, not a cgx.sim.tasks.spec.TaskSpec"),
])
def test_a_bad_spec_path_is_one_line_and_writes_nothing(setup, tmp_path, path, needle):
    write_config, _ = setup
    cfg = write_config(spec=path)
    raw = yaml.safe_load(cfg.read_text())
    raw["paths"]["db"] = str(tmp_path / "never.sqlite")
    cfg.write_text(yaml.safe_dump(raw, sort_keys=False))
    res = cgx("-c", cfg, "run", "--task", "cylinder_mj", "--method", "ppo", "--profile", "smoke", "--seeds", "1")
    assert res.exit_code == 2 and f"tasks.cylinder_mj.spec = '{path}'" in res.output and needle in res.output
    assert not (tmp_path / "never.sqlite").exists()


def test_a_spec_and_a_factory_together_are_refused(setup):
    write_config, _ = setup
    res = cgx("-c", write_config(factory="cylinder_task:make_env"), "config")
    assert res.exit_code == 2 and "tasks.cylinder_mj.spec" in res.output and "not both" in res.output
