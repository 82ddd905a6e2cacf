"""The experiments.yaml task shorthands (cgx.sim.tasks.spec.SHORTHANDS) reach the env."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch

from cgx.config import ConfigError, default_config_path, from_raw, read_yaml
from cgx.sim import scene as S


def _with(cfg, task, **opts):
    out = copy.deepcopy(cfg)
    for k, v in opts.items():
        setattr(out.tasks[task], k, v)
    return out


def _bearing_off_far_side(env) -> torch.Tensor:
    """Angle (deg) between the robot's bearing from the object and the goal's far side."""
    rel = env.base_pos[:, :2] - env.obj_pos[:, :2]
    far = -(env.goal[:, :2] - env.obj_pos[:, :2])
    cos = (rel * far).sum(1) / (rel.norm(dim=1) * far.norm(dim=1)).clamp_min(1e-9)
    return torch.rad2deg(torch.arccos(cos.clamp(-1, 1)))


def test_robot_start_behind_puts_the_goal_ahead(sim_assets):
    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    behind = make_env("box_push", _with(cfg, "box_push", robot_start="behind", robot_start_deg=30.0), 64, 0,
                      assets_root=root)
    around = make_env("box_push", _with(cfg, "box_push", robot_start="around"), 64, 0, assets_root=root)
    off_b, off_a = _bearing_off_far_side(behind), _bearing_off_far_side(around)
    assert float(off_b.max()) <= 30.0 + 1e-6
    assert float(off_a.max()) > 90.0  # anywhere around: some robots start on the goal's side
    for e in (behind, around):
        e.close()


def test_friction_relative_tracking_and_failure_penalty(sim_assets):
    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    c = _with(cfg, "box_push", friction=(0.3, 0.4), position_tracking="relative", failure_penalty=2.0)
    env = make_env("box_push", c, 32, 0, assets_root=root)
    assert float(env.obj_friction.min()) >= 0.3 and float(env.obj_friction.max()) <= 0.4
    terms = {t.name: t for t in env.reward_terms}
    assert terms["object_position_tracking"].params["relative"] is True
    fail = terms["failure_termination"]
    assert fail.group == "task" and math.isclose(fail.weight * S.CONTROL_DT, -2.0)
    env.close()
    plain = make_env("box_push", _with(cfg, "box_push", position_tracking="absolute", failure_penalty=0.0), 4, 0,
                     assets_root=root)
    names = [t.name for t in plain.reward_terms]
    assert "failure_termination" not in names
    assert not plain.reward_terms[names.index("object_position_tracking")].params.get("relative", False)
    plain.close()



def test_contact_sharp_std_reaches_the_exploration_term_of_a_live_env(sim_assets):
    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    env = make_env("chair_transport", _with(cfg, "chair_transport", contact_sharp_std=0.1), 4, 0, assets_root=root)
    term = next(t for t in env.reward_terms if t.name == "ee_contact_tracking")
    assert term.params == {"std": 0.5, "sharp_std": 0.1}
    env.step(torch.zeros(4, 10))
    d = (env.ee_pos - env.target_pos).norm(dim=1)
    row = env._rewards.rows(env, env.reward_terms)[[t.name for t in env.reward_terms].index("ee_contact_tracking")]
    assert np.allclose(row, 0.5 * torch.exp(-d / 0.5).numpy() + 0.5 * torch.exp(-d / 0.1).numpy())
    env.close()


def test_object_speed_cap_clips_the_velocity_term_of_a_live_env(sim_assets):
    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    env = make_env("chair_transport", _with(cfg, "chair_transport", object_speed_cap=0.3), 4, 0, assets_root=root)
    term = next(t for t in env.reward_terms if t.name == "object_velocity_to_goal")
    assert term.params == {"max_speed": 0.3}
    env.step(torch.zeros(4, 10))
    names = [t.name for t in env.reward_terms]
    err = env.goal_err
    speed = (env.obj_vel * err).sum(1) / err.norm(dim=1).clamp_min(1e-6)
    row = env._rewards.rows(env, env.reward_terms)[names.index("object_velocity_to_goal")]
    assert np.allclose(row, speed.clamp(-0.3, 0.3).numpy())
    env.close()
    plain = make_env("chair_transport", cfg, 4, 0, assets_root=root)
    assert next(t for t in plain.reward_terms if t.name == "object_velocity_to_goal").params == {"max_speed": 1.0}
    plain.close()


def test_substeps_keep_the_control_rate_and_the_motion(sim_assets):
    """Two 0.01 s physics steps a control step instead of four of 0.005 s: the same 0.02 s control
    step, the buffers one substep per physics step, and the same commanded motion within a few %."""
    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    coarse = make_env("box_push", _with(cfg, "box_push", substeps=2), 8, 0, assets_root=root)
    fine = make_env("box_push", cfg, 8, 0, assets_root=root)
    assert coarse.substeps == 2 and fine.substeps == S.SUBSTEPS == 4
    assert coarse.dt == fine.dt == S.CONTROL_DT and coarse.max_episode_length == fine.max_episode_length
    assert all(m.opt.timestep == pytest.approx(0.01) for m in coarse.models)
    assert all(m.opt.timestep == pytest.approx(S.PHYSICS_DT) for m in fine.models)
    assert coarse.ctrl.shape[1] == coarse.state_out.shape[1] == coarse.sens_out.shape[1] == 2
    act = torch.zeros(8, 10)
    act[:, 0] = 0.5  # base forward at half the command range, arm at its default pose
    start = [env.base_pos[:, :2].clone() for env in (coarse, fine)]
    t0 = coarse.state[:, 0].copy()
    for _ in range(25):  # 0.5 s
        coarse.step(act)
        fine.step(act)
    assert np.allclose(coarse.state[:, 0] - t0, 25 * S.CONTROL_DT)  # no env reset, no instability reset
    moved = [float((env.base_pos[:, :2] - s0).norm(dim=1).mean()) for env, s0 in zip((coarse, fine), start)]
    assert moved[1] > 0.05 and abs(moved[0] - moved[1]) <= 0.05 * moved[1], moved
    assert coarse.physics_resets_total == 0
    coarse.close()
    fine.close()


@pytest.mark.parametrize("key, value, needle", [
    ("substeps", 0, "tasks.box_push.substeps"),
    ("substeps", 2.5, "tasks.box_push.substeps"),
    ("failure_penalty", -1.0, "tasks.box_push.failure_penalty"),
    ("robot_start", "nearby", "tasks.box_push.robot_start"),
    ("friction", [0.6, 0.2], "tasks.box_push.friction"),
    ("contact_sharp_std", 0.0, "tasks.box_push.contact_sharp_std"),
    ("object_speed_cap", -0.5, "tasks.box_push.object_speed_cap"),
])
def test_bad_task_options_name_the_key(key, value, needle):
    raw = read_yaml(default_config_path())
    raw["tasks"]["box_push"][key] = value
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.")):
        from_raw(raw, "experiments.yaml")


def test_friction_reaches_every_part_of_every_chair_variant_and_nothing_else(make):
    """Variants differ in their number of parts: each env's own object geoms get the friction."""
    from cgx.sim import scene as S

    env = make("chair_transport", num_envs=8)
    parts = {len(S.scene_info(m).object_geoms) for m in env._variant_models}
    assert len(parts) > 1  # the small test set mixes chairs with different numbers of parts
    fr = torch.linspace(0.25, 0.55, 8, dtype=torch.float64)
    env.reset_with(None, friction=fr)
    for i, m in enumerate(env.models):
        base = env._variant_models[int(env.env_variant[i])]
        obj = S.scene_info(base).object_geoms
        others = np.setdiff1d(np.arange(m.ngeom), obj)
        assert np.allclose(m.geom_friction[obj, 0], float(fr[i]))
        assert np.array_equal(m.geom_friction[others], base.geom_friction[others])
