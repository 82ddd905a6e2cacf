"""Sweep expansion: --set grids, named ablations, run identity (hash, folder), validation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cgx.config import ConfigError, read_yaml
from cgx.errors import CgxError
from cgx.experiments.identity import config_hash, run_dir_for, safe_name
from cgx.experiments.sweep import grid_points, parse_grid, parse_seeds, plan_runs, split_values

ROOT = Path(__file__).resolve().parents[2]
RAW = read_yaml(ROOT / "experiments.yaml")


def _plan(**kw):
    args = dict(tasks=["box_push"], methods=["mc+ws"], ablations=None, seeds=[0], profile="smoke", grid=[],
                runs_root="runs")
    args.update(kw)
    return plan_runs(RAW, "experiments.yaml", **args)


def test_split_values_respects_brackets_and_quotes():
    assert split_values("5,25,100") == ["5", "25", "100"]
    assert split_values("[0.1,0.4],[0.6,0.9]") == ["[0.1,0.4]", "[0.6,0.9]"]
    assert split_values("'a,b',c") == ["'a,b'", "c"]


def test_grid_is_the_cartesian_product_with_named_points():
    grid = parse_grid(["assets.contacts.count=5,25", "method.algorithm.advantage_mix=normalised,raw"])
    points = grid_points(grid)
    assert len(points) == 4
    assert points[0] == ({"assets.contacts.count": 5, "method.algorithm.advantage_mix": "normalised"},
                         "assets.contacts.count=5,method.algorithm.advantage_mix=normalised")
    assert grid_points([]) == [({}, "")]
    with pytest.raises(ConfigError):
        parse_grid(["no-equals-sign"])
    with pytest.raises(ConfigError):
        parse_grid(["a=1,,2"])


def test_variants_get_their_own_folder_hash_and_overrides():
    specs = _plan(grid=["assets.contacts.count=5,25,100"], seeds=[0, 1])
    assert len(specs) == 6
    assert {s.variant for s in specs} == {f"assets.contacts.count={n}" for n in (5, 25, 100)}
    assert len({s.config_hash for s in specs}) == 3  # seeds share a hash; the store keys (hash, seed)
    s = specs[0]
    assert s.run_dir == str(Path("runs/box_push/mc+ws/assets.contacts.count=5/seed0").resolve())
    assert s.config().assets.contacts.count == 5 and s.total_updates == s.config().profiles["smoke"].updates


def test_named_ablations_expand_onto_their_method_and_tasks():
    specs = _plan(tasks=["box_push", "chair_transport"], methods=[], ablations=["adv-raw", "candidates-uniform"])
    assert sorted(s.key for s in specs) == ["box_push/mc+ws/adv-raw/seed0", "chair_transport/mc+ws/adv-raw/seed0",
                                            "chair_transport/mc+ws/candidates-uniform/seed0"]
    uni = [s for s in specs if s.variant == "candidates-uniform"][0]
    assert uni.config().assets.contacts.source == "uniform"
    with pytest.raises(CgxError, match="applies to tasks chair_transport"):
        _plan(tasks=["box_push"], methods=[], ablations=["candidates-uniform"])


def test_every_shipped_ablation_expands_to_a_distinct_run():
    with_mcws = {a for a, ab in RAW["ablations"].items() if "mc+ws" in np.atleast_1d(ab["method"]).tolist()}
    on_chairs = [a for a, ab in RAW["ablations"].items()
                 if "chair_transport" in ab.get("tasks", ["chair_transport"]) and a in with_mcws]
    box_only = [a for a in RAW["ablations"] if a not in on_chairs]
    assert "capped-no-failure-bootstrap" in box_only  # a task-limited ablation is planned on its own task
    specs = _plan(methods=["mc+ws"], tasks=["chair_transport"], ablations=on_chairs)
    assert len(specs) == len(on_chairs)  # each ablation's mc+ws run, no plain one
    (plain,) = _plan(tasks=["chair_transport"])
    assert len({s.config_hash for s in specs} | {plain.config_hash}) == len(specs) + 1
    (box,) = _plan(methods=["mc+ws"], tasks=["box_push"], ablations=["capped-no-failure-bootstrap"])
    assert box.train_cfg["algorithm"]["terminal_bootstrap_groups"] == []
    by = {s.variant: s for s in specs}
    assert by["contacts-5"].config().assets.contacts.count == 5
    assert by["contacts-100"].config().assets.contacts.count == 100
    sched = by["schedule-early"].train_cfg["algorithm"]["group_schedules"]["exploration"]
    assert (sched["start"], sched["end"]) == (0.1, 0.4)
    assert by["adv-raw"].train_cfg["algorithm"]["advantage_mix"] == "raw"


def test_learner_overrides_reach_the_train_cfg_and_change_the_hash():
    (plain,) = _plan()
    (raw_mix,) = _plan(grid=["method.algorithm.advantage_mix=raw"])
    assert raw_mix.train_cfg["algorithm"]["advantage_mix"] == "raw"
    assert plain.train_cfg["algorithm"]["advantage_mix"] == "normalised"
    assert plain.config_hash != raw_mix.config_hash
    (again,) = _plan()
    assert again.config_hash == plain.config_hash  # stable


def test_hash_ignores_other_tasks_and_thread_counts_but_not_budgets():
    (plain,) = _plan()
    other = dict(RAW, tasks=dict(RAW["tasks"], dishwasher_open=dict(RAW["tasks"]["dishwasher_open"], episode_length_s=3.0)))
    (same,) = plan_runs(other, "x", tasks=["box_push"], methods=["mc+ws"], ablations=None, seeds=[0],
                        profile="smoke", grid=[], runs_root="runs")
    assert same.config_hash == plain.config_hash
    (threads,) = _plan(grid=["profiles.smoke.torch_threads=2"])
    assert threads.config_hash != plain.config_hash or threads.variant  # a variant is its own identity
    (budget,) = _plan(grid=["profiles.smoke.updates=7"])
    assert budget.config_hash != plain.config_hash and budget.total_updates == 7
    ident = plain.identity()
    ident["profile_cfg"] = dict(ident["profile_cfg"])
    assert config_hash(ident) == plain.config_hash
    assert "torch_threads" not in ident["profile_cfg"]


@pytest.mark.parametrize("kw, fragment", [
    (dict(tasks=["sofa_lift"]), "unknown task 'sofa_lift'"),
    (dict(methods=["dqn"]), "unknown method 'dqn'"),
    (dict(ablations=["nope"]), "unknown ablation 'nope'"),
    (dict(profile="huge"), "no such profile"),
    (dict(grid=["profiles.smoke.updates=many"]), "profiles.smoke.updates"),
    (dict(grid=["method.algorithm.no_such_key=1"]), "no_such_key"),
])
def test_bad_selections_are_one_line_errors(kw, fragment):
    with pytest.raises((ConfigError, CgxError)) as info:
        _plan(**kw)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_seeds_and_names():
    assert parse_seeds(3, None, 5) == [0, 1, 2]
    assert parse_seeds(None, "4,7", 5) == [4, 7]
    assert parse_seeds(None, None, 2) == [0, 1]
    with pytest.raises(CgxError):
        parse_seeds(None, "1,x", 5)
    assert safe_name("a.b=[1,2]") == "a.b=_1,2"
    assert run_dir_for("r", "t", "mc+ws", "", 3) == Path("r/t/mc+ws/seed3")


def test_execution_only_profile_keys_do_not_change_the_hash():
    base = _plan()[0].config_hash
    raw = dict(RAW, profiles={**RAW["profiles"], "smoke": {**RAW["profiles"]["smoke"], "eval_episodes": 99,
                                                           "save_interval": 1, "torch_threads": 2}})
    assert plan_runs(raw, "experiments.yaml", tasks=["box_push"], methods=["mc+ws"], ablations=None, seeds=[0],
                     profile="smoke", grid=[], runs_root="runs")[0].config_hash == base
    raw["profiles"]["smoke"]["updates"] = 5
    assert plan_runs(raw, "experiments.yaml", tasks=["box_push"], methods=["mc+ws"], ablations=None, seeds=[0],
                     profile="smoke", grid=[], runs_root="runs")[0].config_hash != base


def test_imported_sets_are_known_by_their_manifest(tmp_path):
    import json

    out = tmp_path / "assets"
    manifest = out / "my-chairs" / "manifest.json"
    manifest.parent.mkdir(parents=True)
    manifest.write_text(json.dumps({"set": "my-chairs", "objects": [{"name": "a", "hash": "1", "path": "a"}]}))
    raw = dict(RAW, assets={**RAW["assets"], "out": str(out)},
               tasks={**RAW["tasks"], "chair_transport": {"sets": ["my-chairs"]}})
    plan = lambda: plan_runs(raw, "experiments.yaml", tasks=["chair_transport"], methods=["mc+ws"], ablations=None,
                             seeds=[0], profile="smoke", grid=[], runs_root="runs")[0]
    first = plan()
    assert first.raw["assets"]["out"] == str(out.resolve())
    manifest.write_text(json.dumps({"set": "my-chairs", "objects": [{"name": "a", "hash": "2", "path": "a"}]}))
    assert plan().config_hash != first.config_hash  # new object content, new run identity


def test_an_ablation_over_several_methods_sets_the_weights_of_each():
    raw = dict(RAW, selections={}, ablations={"led": {"method": ["ppo", "mc+ws", "mc+ws-noexp"],
                                       "set": {"weights.initial": {"task": 0.1, "exploration": 0.75},
                                               "weights.window": [0.1, 0.3]}}})
    specs = plan_runs(raw, "experiments.yaml", tasks=["box_push"], methods=None, ablations=["led"], seeds=[0, 1],
                      profile="smoke", grid=[], runs_root="runs")
    assert [(s.method, s.variant, s.seed) for s in specs] == [
        ("ppo", "led", 0), ("ppo", "led", 1), ("mc+ws", "led", 0), ("mc+ws", "led", 1),
        ("mc+ws-noexp", "led", 0), ("mc+ws-noexp", "led", 1)]
    sched = {s.method: s.train_cfg["algorithm"]["group_schedules"] for s in specs}
    assert sched["ppo"]["exploration"] == {"kind": "constant", "value": 0.75}
    assert sched["mc+ws"]["task"]["from"] == 0.1 and sched["mc+ws"]["task"]["start"] == 0.1
    assert "exploration" not in sched["mc+ws-noexp"]
    assert specs[2].run_dir.endswith("box_push/mc+ws/led/seed0")
    # The paper's weights written out are the defaults: same hash as the plain method.
    (plain,) = _plan()
    paper = dict(RAW, weights={"initial": {"task": 0.75, "exploration": 0.1, "regularisation": 0.15},
                               "final": {"exploration": 0.01, "regularisation": 0.24}})
    (same,) = plan_runs(paper, "x", tasks=["box_push"], methods=["mc+ws"], ablations=None, seeds=[0],
                        profile="smoke", grid=[], runs_root="runs")
    assert same.config_hash == plain.config_hash
    # --method with --ablation picks among the ablation's methods (and adds no plain runs).
    (only,) = plan_runs(raw, "experiments.yaml", tasks=["box_push"], methods=["mc+ws"], ablations=["led"], seeds=[0],
                        profile="smoke", grid=[], runs_root="runs")
    assert (only.method, only.variant) == ("mc+ws", "led")
    with pytest.raises(CgxError, match="none of --method ppo\+ws"):
        plan_runs(raw, "experiments.yaml", tasks=["box_push"], methods=["ppo+ws"], ablations=["led"], seeds=[0],
                  profile="smoke", grid=[], runs_root="runs")
    with pytest.raises(CgxError, match="unknown method 'sac'"):
        plan_runs(dict(raw, selections={}, ablations={"x": {"method": ["mc", "sac"]}}), "experiments.yaml", tasks=["box_push"],
                  methods=None, ablations=["x"], seeds=[0], profile="smoke", grid=[], runs_root="runs")


def test_an_unset_added_profile_key_keeps_the_hash_and_a_set_one_changes_it():
    (plain,) = _plan()
    assert "std_range" not in plain.identity()["profile_cfg"]  # unset: hashes as before the key existed
    (clamped,) = _plan(grid=["profiles.smoke.std_range=[0.1,0.25]"])
    assert clamped.identity()["profile_cfg"]["std_range"] == [0.1, 0.25]
    assert clamped.train_cfg["actor"]["distribution_cfg"]["std_range"] == [0.1, 0.25]
    assert clamped.config_hash != plain.config_hash
    assert "contact_sharp_std" not in plain.identity()["task_cfg"]  # a task key added later, the same way
    (sharp,) = _plan(grid=["tasks.box_push.contact_sharp_std=0.1"])
    assert sharp.identity()["task_cfg"]["contact_sharp_std"] == 0.1 and sharp.config_hash != plain.config_hash
    assert "object_speed_cap" not in plain.identity()["task_cfg"]
    (capped,) = _plan(grid=["tasks.box_push.object_speed_cap=0.3"])
    assert capped.identity()["task_cfg"]["object_speed_cap"] == 0.3 and capped.config_hash != plain.config_hash
    assert "substeps" not in plain.identity()["task_cfg"]
    (coarse,) = _plan(grid=["tasks.box_push.substeps=2"])
    assert coarse.identity()["task_cfg"]["substeps"] == 2 and coarse.config_hash != plain.config_hash
    assert "std_schedule" not in plain.identity()["profile_cfg"]
    spec = {"kind": "linear", "from": 0.2, "to": 0.05, "start": 0.5, "end": 0.9, "unit": "fraction"}
    raw = dict(RAW, selections={}, ablations={"anneal": {"method": "mc+ws", "set": {"profiles.smoke.std_schedule": spec}}})
    (anneal,) = plan_runs(raw, "experiments.yaml", tasks=["box_push"], methods=["mc+ws"], ablations=["anneal"], seeds=[0],
                          profile="smoke", grid=[], runs_root="runs")
    assert anneal.identity()["profile_cfg"]["std_schedule"] == spec
    assert anneal.train_cfg["algorithm"]["std_schedule"] == spec and anneal.config_hash != plain.config_hash
    assert "obs_history" not in plain.identity()["profile_cfg"]
    (stacked,) = _plan(grid=["profiles.smoke.obs_history=3"])
    assert stacked.identity()["profile_cfg"]["obs_history"] == 3 and stacked.config_hash != plain.config_hash


def test_auto_jobs_fills_the_cores_at_each_runs_profile_threads():
    from cgx.experiments.executors import auto_jobs

    one = _plan()  # the smoke profile: 1 torch thread
    two = plan_runs(dict(RAW, profiles={**RAW["profiles"], "smoke": {**RAW["profiles"]["smoke"], "torch_threads": 2}}),
                    "x", tasks=["box_push"], methods=["mc+ws"], ablations=None, seeds=[0, 1, 2], profile="smoke",
                    grid=[], runs_root="runs")
    assert auto_jobs(one * 5, cores=2) == 2 and auto_jobs(one * 5, cores=8) == 5  # at most the runs to do
    assert auto_jobs(one, cores=2) == 1 and auto_jobs([], cores=2) == 1
    assert auto_jobs(two, cores=2) == 1 and auto_jobs(two, cores=4) == 2 and auto_jobs(two, cores=1) == 1
    assert auto_jobs(one * 3 + two[:1], cores=4) == 2  # the hungriest run sets the share (not 4)
    sim = plan_runs(dict(RAW, profiles={**RAW["profiles"], "smoke": {**RAW["profiles"]["smoke"], "sim_threads": 2}}),
                    "x", tasks=["box_push"], methods=["mc+ws"], ablations=None, seeds=[0, 1], profile="smoke",
                    grid=[], runs_root="runs")
    assert auto_jobs(sim, cores=2) == 1  # MuJoCo's threads count too
