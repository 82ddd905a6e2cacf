"""Smoke tests of ``benchmarks/``: each script at a few envs and steps, checked on what it prints.

Why: the benchmarks reach into cgx internals and rsl_rl, and nothing ran them, so one stopped
working unnoticed (issue 31: stock PPO handed the multi-critic's options). Sizes here are far
too small for the numbers to mean anything; the checks are on the table's shape and on ratios
being the ratios of what the script measured.
"""

from __future__ import annotations

import inspect
import json
import re
import runpy

import pytest
from scripts_helpers import ROOT, RUN_CHECKPOINT, RUN_ENVS

NUM = r"([-\d.,]+)"


def _num(s: str) -> float:
    return float(s.replace(",", ""))


def test_benchmarks_env_throughput(run_script, box_assets):
    common = ("--tasks", "box_push", "--steps", 10, "--threads", 1, "--assets", box_assets)
    code, out = run_script("benchmarks/env_throughput.py", *common, "--num-envs", 2, 4, "--json")
    assert code == 0
    rows = json.loads(out)
    assert [r["num_envs"] for r in rows] == [2, 4]
    for r in rows:
        assert set(r) == {"task", "num_envs", "sim_threads", "structure_groups", "env_steps_per_s", "raw_steps_per_s",
                          "ratio", "raw_replay_steps_per_s", "ratio_replay"}
        assert r["task"] == "box_push" and r["sim_threads"] == 1
        assert r["ratio"] == pytest.approx(r["env_steps_per_s"] / r["raw_steps_per_s"])
        assert r["ratio_replay"] == pytest.approx(r["env_steps_per_s"] / r["raw_replay_steps_per_s"])
        assert 0.0 < r["ratio"] < 1.5 and 0.0 < r["ratio_replay"] < 1.5  # the env does the raw rollout's work and more
    code, out = run_script("benchmarks/env_throughput.py", *common, "--num-envs", 2)
    m = re.fullmatch(rf"box_push +N= +2 threads=1 groups= *\d+ +env +{NUM}/s +raw +{NUM}/s +ratio {NUM} +"
                     rf"replay +{NUM}/s +ratio {NUM}\n", out)
    assert code == 0 and m, out
    env, raw, ratio = map(_num, m.group(1, 2, 3))
    assert ratio == pytest.approx(env / raw, abs=2e-3)


def _learner():
    return runpy.run_path(str(ROOT / "benchmarks" / "learner_throughput.py"))


def test_learner_throughput_stock_gets_only_what_stock_ppo_takes():
    from rsl_rl.algorithms import PPO

    from cgx.config import default_config
    from cgx.rl.methods import build_train_cfg

    bench = _learner()
    cfg = build_train_cfg("mc+ws", default_config().profiles["cpu"])
    stock = bench["_stock_cfg"](cfg)
    takes = set(inspect.signature(PPO.__init__).parameters)
    assert stock["algorithm"]["class_name"] == "rsl_rl.algorithms:PPO"
    assert set(stock["algorithm"]) - {"class_name"} <= takes
    dropped = set(cfg["algorithm"]) - set(stock["algorithm"])
    assert {"multi_critic", "groups", "group_schedules", "total_updates", "advantage_mix", "advantage_std_floor",
            "terminal_bootstrap_groups", "actor_output_init_gain"} <= dropped
    # an honest comparison: what is learnt from, how, and with which networks is the same
    shared = set(cfg["algorithm"]) & takes
    assert {"num_learning_epochs", "num_mini_batches", "learning_rate", "clip_param"} <= shared
    assert all(stock["algorithm"][k] == cfg["algorithm"][k] for k in shared)
    for key in ("actor", "critic", "num_steps_per_env", "obs_groups"):
        assert stock[key] == cfg[key]
    assert cfg["algorithm"]["class_name"] != stock["algorithm"]["class_name"]  # the input is left as it was


def test_benchmarks_learner_throughput(run_script):
    common = ("--threads", 1, "--envs", 8, "--steps", 4, "--reps", 1)
    code, out = run_script("benchmarks/learner_throughput.py", "--networks", "mlp,lstm", *common, "--json")
    rows = json.loads(out)
    assert [(r["network"], r["threads"], r["num_envs"], r["steps"]) for r in rows] == [("mlp", 1, 8, 4),
                                                                                       ("lstm", 1, 8, 4)]
    for r in rows:
        assert r["ratio"] == pytest.approx(r["multi_critic_samples_per_s"] / r["stock_samples_per_s"])
        assert r["stock_samples_per_s"] == pytest.approx(8 * 4 / r["stock_s"])
        assert 0.2 < r["ratio"] < 5 and 0.2 < r["ratio_cpu"] < 5
    assert code == (0 if all(r["ratio"] >= 0.9 for r in rows) else 1)  # the exit code says whether the target holds

    code, out = run_script("benchmarks/learner_throughput.py", "--networks", "mlp", *common)
    head, columns, row = out.splitlines()
    assert head.startswith("learner update throughput, 8 envs x 4 steps, median of 1")
    assert columns.split() == ["network", "threads", "stock", "samples/s", "multi-critic", "samples/s", "ratio",
                               "cpu-time", "ratio"]
    cells = row.split()
    assert cells[:2] == ["mlp", "1"]
    stock, multi_critic, ratio = map(float, cells[2:5])
    assert ratio == pytest.approx(multi_critic / stock, rel=0.01)
    assert ("below target" in row) == (ratio < 0.9) and code == (ratio < 0.9)


def test_benchmarks_step_split(run_script, box_assets):
    code, out = run_script("benchmarks/step_split.py", "--tasks", "box_push", "--num-envs", 4, "--steps", 10,
                           "--threads", 1, "--assets", box_assets)
    m = re.fullmatch(rf"box_push +N=4: step {NUM} ms = physics {NUM} \+ rest {NUM}; bare replay {NUM} ms; "
                     rf"rest without physics {NUM} ms\n", out)
    assert code == 0 and m, out
    step, physics, rest, replay, alone = map(_num, m.groups())
    assert step == pytest.approx(physics + rest, abs=2e-3)
    assert 0 < physics < step and replay > 0 and alone > 0


def test_benchmarks_policy_physics(run_script, smoke_run):
    r = smoke_run
    code, out = run_script("benchmarks/policy_physics.py", r.run_id, "--db", r.db, "--threads", 1, "--steps", 2,
                           "--warmup", 0)
    m = re.fullmatch(rf"run {r.run_id} checkpoint {RUN_CHECKPOINT}, {RUN_ENVS} envs, 1 thread\(s\): {NUM} s per 24 "
                     rf"steps, physics {NUM}%, {NUM} samples/s, 1.00x the first\n", out)
    assert code == 0 and m, out
    seconds, share, samples = map(_num, m.groups())
    assert 0 <= share <= 100
    assert samples == pytest.approx(RUN_ENVS * 24 / seconds, rel=0.05)

    code, out = run_script("benchmarks/policy_physics.py", r.run_dir, "--stages")
    head, *lines = out.splitlines()
    assert code == 0 and re.match(rf"run folder .*: 1 envs x 4 mj_step, {NUM} us a step; contacts", head), out
    shares = {}
    for line in lines:
        name, us, share = re.fullmatch(rf" +(\w+) +{NUM} us +{NUM}%", line).groups()
        shares[name] = float(share)
    assert shares["step"] == 100.0 and {"forward", "constraint", "col_narrow"} <= set(shares)
    assert all(0 <= s <= 100.0 for s in shares.values())

    code, out = run_script("benchmarks/policy_physics.py", r.run_dir, "--options")
    head, *lines = out.splitlines()
    base = re.match(rf"run folder .*: {NUM} us a control step \(4 x mj_step\), the scene's settings", head)
    assert code == 0 and base, out
    trials = [re.fullmatch(rf"  (.+?) +{NUM} us  {NUM}x", line).groups() for line in lines]
    assert [t[0] for t in trials] == ["ls_iterations 10", "iterations 10", "tolerance 1e-6", "solver CG",
                                      "cone elliptic", "2 substeps of 2x dt"]
    for _, us, speedup in trials:
        assert float(speedup) == pytest.approx(_num(base.group(1)) / _num(us), rel=0.05, abs=0.01)


def test_benchmarks_training_throughput(run_script, box_assets):
    args = ("--tasks", "box_push", "--envs", 8, "--steps", 4, "--updates", 3, "--threads", 1, "--assets", box_assets)
    code, out = run_script("benchmarks/training_throughput.py", *args, "--json")
    assert code == 0
    (r,) = json.loads(out)
    samples = 8 * 4
    assert r["task"] == "box_push" and r["num_envs"] == 8 and r["steps"] == 4
    # the limit is the sequential one from the env alone and the learner alone; training is what
    # the runner's own collection and learning times give
    assert r["limit_sps"] == pytest.approx(1 / (1 / r["sim_sps"] + 1 / r["learn_sps"]))
    assert r["train_sps"] == pytest.approx(1 / (1 / r["collect_sps"] + 1 / r["learn_sps"]))
    assert r["train_over_limit"] == pytest.approx(r["train_sps"] / r["limit_sps"])
    assert 0.05 < r["train_over_limit"] < 1.5 and r["collect_sps"] < 1.5 * r["sim_sps"]  # the policy costs time
    assert min(r["sim_sps"], r["learn_sps"]) > samples  # at least one rollout's samples a second
    code, out = run_script("benchmarks/training_throughput.py", *args)
    head, row = out.splitlines()
    assert code == 0 and head.split()[:8] == ["task", "N", "sim", "collect", "learn", "limit", "train", "train/limit"]
    assert row.split()[0] == "box_push" and 0.05 < float(row.split()[-1]) < 1.5


def test_benchmarks_gpu_throughput(run_script, box_assets):
    pytest.importorskip("mujoco_warp")
    common = ("--tasks", "box_push", "--num-envs", 4, "--steps", 2, "--updates", 2, "--assets", box_assets,
              "--backends", "warp", "rollout", "--device", "cpu")
    code, out = run_script("benchmarks/gpu_throughput.py", *common, "--json")
    assert code == 0
    rows = json.loads(out)
    assert [(r["backend"], r["num_envs"]) for r in rows] == [("warp", 4), ("rollout", 4)]
    warp, roll = rows
    assert warp["physics_over_rollout"] == pytest.approx(warp["physics_sps"] / roll["physics_sps"])
    for r in rows:  # the host's share of a step is the step less its physics calls
        assert r["host_sps"] > r["env_sps"] > 0
    for net in ("mlp", "lstm"):
        assert warp[f"train_sps_{net}"] > 0 and roll[f"train_sps_{net}"] > 0
        limit = 1.0 / (1.0 / roll["env_sps"] + 1.0 / roll[f"learn_sps_{net}"])
        assert roll[f"limit_sps_{net}"] == pytest.approx(limit)
    code, out = run_script("benchmarks/gpu_throughput.py", *common, "--networks", "mlp")
    lines = out.splitlines()
    assert code == 0 and lines[0].split()[:6] == ["task", "backend", "N", "physics", "env", "host"]
    assert "warp on cpu: CPU" in lines[0]
    assert re.match(r"box_push +warp +4 .* physics/rollout \d", lines[1]), out
    assert re.match(r"box_push +rollout +4 .* limit mlp \d", lines[2]), out
    code, out = run_script("benchmarks/gpu_throughput.py", *common[:-5], "--backends", "rollout", "--networks", "--json")
    (row,) = json.loads(out)  # no learner timed: physics, env and host only
    assert code == 0 and not [k for k in row if k.startswith(("train_", "learn_", "limit_"))] and row["host_sps"] > 0


def test_benchmarks_gpu_session_dry_run_on_the_cpu(box_assets, tmp_path):
    """The GPU session's measurement, on Warp's CPU device at tiny sizes: every file it sends back."""
    import os
    import subprocess
    import tarfile

    pytest.importorskip("mujoco_warp")
    out = tmp_path / "out"
    out.mkdir()
    env = os.environ | {"SKIP_INSTALL": "1", "DEVICE": "cpu", "TASKS": "box_push", "CHECK_ENVS": "2",
                        "CHECK_STEPS": "2", "SIZES": "2", "NETWORKS": "mlp", "UPDATES": "2",
                        "PAPER": "--profile smoke --backend warp", "BUDGET": "400", "ASSETS": str(box_assets),
                        "OUT": str(out), "TMPDIR": str(tmp_path),
                        "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    res = subprocess.run(["bash", "benchmarks/gpu_session.sh", "measure"], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    sent = sorted(p.name for p in out.iterdir())
    assert sent == ["device.txt", "env_check_box_push.json", "gpu_throughput.jsonl", "log.txt", "paper-run.tar.gz",
                    "paper_run.log"]
    check = json.loads((out / "env_check_box_push.json").read_text())
    assert check["backend"] == "warp" and check["num_envs"] == 2 and check["max_state_error_vs_rollout"] is not None
    (row,) = [json.loads(line) for line in (out / "gpu_throughput.jsonl").read_text().splitlines()]
    assert row["backend"] == "warp" and row["train_sps_mlp"] > 0
    assert "1 trained" in (out / "paper_run.log").read_text()
    with tarfile.open(out / "paper-run.tar.gz") as tar:
        assert "paper-run/runs.csv" in tar.getnames()
    usage = subprocess.run(["bash", "benchmarks/gpu_session.sh"], cwd=ROOT, capture_output=True, text=True)
    assert usage.returncode == 2 and "gpu_session.sh prepare" in usage.stdout
