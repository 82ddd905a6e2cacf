"""Backend ``warp`` (MuJoCo Warp on Warp's CPU device) against ``rollout``: the same initial states
and actions give the same states (to float32's reach, below), reward groups and outcomes; resets
and mass/friction randomisation reach the device; ``cgx run --backend warp`` trains into the store.

How close is close (measured over 12 control steps, 4 envs, actions uniform in +-0.3, the spread
of the cpu profile's initial policy): the states within 1.5e-6 (positions) and 2e-5 (velocities),
reward groups within 1e-5. At full-range random actions (+-1) the arm whips at 17 rad/s, and the
first contact that starts in a different substep (convex collisions in float32 against float64)
parts the two by 0.03 rad/s within 12 steps. Right after a reset the object touches the floor at
distance exactly 0, and whether its contacts engage in the first substep is rounding (cgx.sim.physics.warp):
so these start with the object 1e-5 m into the floor.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import yaml
from typer.testing import CliRunner

pytest.importorskip("mujoco_warp")

from cgx.cli import app  # noqa: E402
from cgx.store import Store  # noqa: E402

STEPS = 12  # control steps (48 physics steps at the default 4 substeps)


@pytest.fixture(scope="module")
def pairs(sim_assets):
    """task -> (warp env, rollout env): 4 envs each, seed 0, on the small asset sets."""
    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    out = {}
    for task in ("box_push", "chair_transport", "dishwasher_open"):
        out[task] = tuple(make_env(task, cfg, 4, 0, assets_root=root, sim_threads=1, backend=b)
                          for b in ("warp", "rollout"))
    yield out
    for envs in out.values():
        for e in envs:
            e.close()


def _actions(env, steps, seed=1, scale=0.3):
    g = torch.Generator().manual_seed(seed)
    return [(torch.rand(env.num_envs, env.num_actions, generator=g) * 2 - 1) * scale for _ in range(steps)]


@pytest.mark.parametrize("task", ["box_push", "chair_transport", "dishwasher_open"])
def test_warp_steps_as_rollout(pairs, task):
    warp, ref = pairs[task]
    assert warp.physics.name == "warp" and ref.physics.name == "rollout"
    np.testing.assert_array_equal(warp.state, ref.state)  # the resets drew the same episodes
    if warp.kind == "free":  # the object 10 um into the floor: its contacts engage in both (module doc)
        for env in (warp, ref):
            env.state[:, warp.info.s_qpos + warp.info.obj_qpos[2]] -= 1e-5
    for a in _actions(warp, STEPS):
        ow, rw, dw, ew = warp.step(a)
        orf, rr, dr, er = ref.step(a)
        assert np.abs(warp.state - ref.state).max() < 1e-4
        torch.testing.assert_close(ew["reward_groups"], er["reward_groups"], atol=1e-4, rtol=0)
        torch.testing.assert_close(ow["policy"], orf["policy"], atol=1e-4, rtol=0)
        assert torch.equal(dw, dr)
        assert torch.equal(ew["episodes"]["outcome"], er["episodes"]["outcome"])
        assert np.array_equal(warp._contact_np, ref._contact_np)
    assert not warp.physics.overflowed()


def test_chairs_of_one_structure_are_worlds_of_one_model(pairs):
    """Two procedural chairs differ only in numbers: one Warp model, their geometry batched per world."""
    warp, _ = pairs["chair_transport"]
    variants = warp.env_variant.tolist()
    assert any(len(set(variants[g.start:g.end])) > 1 for g in warp.physics.groups)
    batched = set().union(*(g.batched for g in warp.physics.groups))
    assert {"geom_size", "geom_pos", "body_mass"} <= batched
    for g in warp.physics.groups:
        sizes = g.model.geom_size.numpy()
        for w in range(g.end - g.start):
            np.testing.assert_allclose(sizes[w], warp.models[g.start + w].geom_size, rtol=1e-6)


def test_resets_write_the_randomised_mass_and_friction_to_the_device(pairs):
    warp, _ = pairs["box_push"]
    ids = torch.tensor([1, 3])
    warp.reset_with(ids, friction=torch.tensor([0.11, 0.77]), mass=torch.tensor([9.0, 31.0]))
    ph = warp.physics
    (g,) = ph.groups
    friction = g.model.geom_friction.numpy()
    mass = g.model.body_mass.numpy()
    for i in range(warp.num_envs):
        m = warp.models[i]
        np.testing.assert_allclose(friction[i], m.geom_friction, rtol=1e-6)
        np.testing.assert_allclose(mass[i], m.body_mass, rtol=1e-6)
    obj = warp.info.object_geoms
    assert np.allclose(friction[1, obj, 0], 0.11) and np.allclose(friction[3, obj, 0], 0.77)
    assert mass[1, warp.info.object_bodies].sum() == pytest.approx(9.0, rel=1e-5)
    # a checkpoint's object params restore onto the device too
    saved = ph.object_params()
    warp.reset_with(ids, friction=torch.tensor([0.5, 0.5]), mass=torch.tensor([5.0, 5.0]))
    ph.load_object_params(saved)
    assert np.allclose(g.model.geom_friction.numpy()[3, obj, 0], 0.77)


def test_cgx_run_backend_warp_trains_and_evaluates_into_the_store(sim_assets, tmp_path):
    from pathlib import Path

    _, root = sim_assets
    raw = yaml.safe_load((Path(__file__).resolve().parents[2] / "experiments.yaml").read_text())
    raw["assets"]["out"] = str(root)
    raw["evaluation"]["also_stochastic"] = False
    raw["profiles"]["smoke"]["episode_length_s"] = 0.5  # 25 control steps: Warp's CPU device is slow
    raw["paths"] = {"runs": str(tmp_path / "runs"), "db": str(tmp_path / "results.sqlite"),
                    "reports": str(tmp_path / "reports")}
    cfg = tmp_path / "exp.yaml"
    cfg.write_text(yaml.safe_dump(raw, sort_keys=False))
    args = ["-c", str(cfg), "run", "--task", "box_push", "--method", "ppo", "--profile", "smoke", "--seeds", "1",
            "--backend", "warp"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    with Store(tmp_path / "results.sqlite", readonly=True) as store:
        (run,) = store.select_runs()
        ep = store.episodes_df(deterministic=True)
    assert run["status"] == "finished" and run["variant"] == "profiles.smoke.backend=warp"
    assert len(ep) == 4
    stored = json.loads(run["config_json"])["raw"]
    assert stored["profiles"]["smoke"]["backend"] == "warp"  # what `cgx eval` rebuilds the env from


def test_env_check_backend_warp_reports_throughput_and_the_difference_from_rollout(sim_assets):
    res = CliRunner().invoke(app, ["--set", f"assets.out={sim_assets[1]}", "env", "check", "box_push", "-n", "2",
                                   "-k", "4", "--backend", "warp", "--device", "cpu", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["backend"] == "warp" and d["env_steps_per_s"] > 0 and d["overflowed"] is False
    assert 0 <= d["max_state_error_vs_rollout"] < 0.1  # random actions in +-1: the module doc's parting
    assert d["cuda_graphs"] == 0  # a CPU device launches kernels one by one


def test_a_device_that_cannot_record_a_graph_launches_one_by_one(pairs, monkeypatch):
    """Where a CUDA graph cannot be recorded, the backend warns and steps without one: the same states."""
    from cgx.sim.physics import warp as W

    model = pairs["box_push"][0].physics.models[0]
    plain = W.WarpPhysics([model], [0, 0], [0], 4, device="cpu", cuda_graph=False)

    class NoCapture:
        def __enter__(self):
            raise RuntimeError("graph capture is not supported here")

        def __exit__(self, *exc):
            return False

    monkeypatch.setattr(W.wp, "ScopedCapture", NoCapture)
    with pytest.warns(RuntimeWarning, match="no CUDA graph for envs 0-1"):
        fallback = W.WarpPhysics([model], [0, 0], [0], 4, device="cpu", cuda_graph=True)
    assert fallback.cuda_graphs == 0 and plain.cuda_graphs == 0
    for p in (plain, fallback):
        p.state[:] = pairs["box_push"][1].state[:2]
        p.ctrl[:] = 0.1
        p.step()
    np.testing.assert_array_equal(fallback.state_out, plain.state_out)


def test_a_failed_env_starts_its_solver_afresh(pairs):
    """A NaN warm start fails a world at every step (MuJoCo Warp starts its solver from it);
    ``reset_solver``, which the env calls for the envs it resets after a physics failure, clears it."""
    from cgx.sim.physics.warp import WarpPhysics

    env = pairs["box_push"][0]
    model = env.physics.models[0]
    start = pairs["box_push"][1].state[:2].copy()
    start[:, env.info.s_qpos + env.info.obj_qpos[2]] -= 1e-5  # the object in contact: constraint rows
    kept, cleared = (WarpPhysics([model], [0, 0], [0], 4, device="cpu") for _ in range(2))
    for p in (kept, cleared):
        w = p.groups[0].data.qacc_warmstart.numpy()
        w[1] = np.nan
        p.groups[0].data.qacc_warmstart.assign(w)
        p.state[:], p.ctrl[:] = start, 0.0
        p.step()
        assert np.isfinite(p.state_out[0]).all() and not np.isfinite(p.state_out[1]).all()
    cleared.reset_solver(np.array([1]))
    for p in (kept, cleared):
        p.state[:] = start  # the env's reset of the failed env
        p.step()
    assert np.isfinite(cleared.state_out).all()
    assert not np.isfinite(kept.state_out[1]).all()  # what the env saw before reset_solver existed
