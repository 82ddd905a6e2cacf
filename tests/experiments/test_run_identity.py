"""What a run is: the logger is a setting outside its identity, and its config is parsed once."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from cgx.cli import app
from cgx.config import apply_overrides, read_yaml
from cgx.experiments.executors import cap_threads
from cgx.experiments.sweep import plan_runs
from cgx.rl.methods import build_train_cfg, with_logger

ROOT = Path(__file__).resolve().parents[2]
RAW = read_yaml(ROOT / "experiments.yaml")
runner = CliRunner()


def _plan(raw, **kw):
    args = dict(tasks=["box_push", "chair_transport"], methods=["mc+ws", "ppo"], ablations=None, seeds=[0, 1],
                profile="smoke", grid=[], runs_root="runs")
    args.update(kw)
    return plan_runs(raw, "experiments.yaml", **args)


def _dry_run(tmp_path, *args):
    r = runner.invoke(app, [*args, "run", "--task", "toy_push", "--method", "mc+ws", "--seeds", "2", "--profile",
                            "smoke", "--runs-dir", str(tmp_path / "runs"), "--db", str(tmp_path / "r.sqlite"),
                            "--dry-run", "--json"])
    return r


def test_the_logger_changes_no_hash_and_no_folder():
    plain = _plan(RAW)
    for logger in ("wandb", "neptune"):
        other = _plan(apply_overrides(RAW, {"logging.logger": logger, "logging.project": "cgx"}))
        assert [(s.config_hash, s.run_dir) for s in other] == [(s.config_hash, s.run_dir) for s in plain]
        assert [s.config().logging.logger for s in other] == [logger] * len(other)


def test_the_logger_as_a_variant_is_one_clear_error(tmp_path):
    r = runner.invoke(app, ["run", "--task", "toy_push", "--method", "mc+ws", "--profile", "smoke", "--set",
                            "method.logger=wandb", "--runs-dir", str(tmp_path / "runs"), "--dry-run"])
    assert r.exit_code == 2
    assert "logging.logger=wandb" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_the_global_logger_setting_plans_the_same_runs(tmp_path):
    plain, wandb = _dry_run(tmp_path), _dry_run(tmp_path, "--set", "logging.logger=wandb")
    assert plain.exit_code == 0 and wandb.exit_code == 0, plain.output + wandb.output
    assert json.loads(wandb.stdout) == json.loads(plain.stdout)


def test_the_runner_gets_the_configured_logger_and_the_hashed_cfg_keeps_tensorboard():
    spec = _plan(RAW)[0]
    cfg = with_logger(spec.train_cfg, "wandb", "cgx-runs")
    assert (cfg["logger"], cfg["wandb_project"]) == ("wandb", "cgx-runs")
    assert spec.train_cfg["logger"] == "tensorboard" and "wandb_project" not in spec.train_cfg
    assert with_logger(spec.train_cfg, "tensorboard", "ignored") == spec.train_cfg
    prof = spec.config().profiles["smoke"]
    assert build_train_cfg("mc+ws", prof)["logger"] == "tensorboard"


def test_a_spec_parses_its_config_once_and_a_thread_cap_keeps_it_true():
    specs = _plan(RAW)
    first = specs[0]
    assert first.config() is first.config()
    # the specs of one variant share the config parsed for it
    same_variant = [s for s in specs if s.method == first.method]
    assert all(s.config() is first.config() for s in same_variant)
    assert first.config().assets.out == first.raw["assets"]["out"] and Path(first.raw["assets"]["out"]).is_absolute()
    capped = cap_threads(first, 1)
    assert capped.raw["profiles"]["smoke"]["torch_threads"] == 1
    assert capped.config().profiles["smoke"].torch_threads == 1 == capped.config().profiles["smoke"].sim_threads
    assert first.config().profiles["smoke"].torch_threads == RAW["profiles"]["smoke"].get("torch_threads", 1)
    # a worker rebuilds the spec from JSON and parses the raw tree it was given
    again = type(first).from_json(json.loads(json.dumps(capped.to_json())))
    assert again.config().profiles["smoke"].torch_threads == 1
