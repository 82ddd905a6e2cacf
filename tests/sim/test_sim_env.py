"""The vectorised env: contract, determinism, NaN isolation, randomisation, and scripted behaviours."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from cgx.sim import robot as R
from cgx.sim.tasks import OUTCOMES

P = R.DEFAULT_PARAMS


def run(env, policy, steps):
    """Step ``env`` with ``policy(env) -> actions``; returns the list of (step, episodes dict) that ended."""
    ended = []
    for t in range(steps):
        _, _, _, ex = env.step(policy(env))
        if len(ex["episodes"]["env_ids"]):
            ended.append((t, ex["episodes"]))
    return ended


def first_outcomes(ended, n):
    """env id -> outcome name of its first finished episode."""
    out = {}
    for _, ep in ended:
        for i, o in zip(ep["env_ids"].tolist(), ep["outcome"].tolist()):
            out.setdefault(i, OUTCOMES[o])
    return [out.get(i) for i in range(n)]


def hold(arm_q, height):
    """Actions that stand still at ``height`` with the arm at ``arm_q``."""
    arm = torch.tensor(R.arm_to_action(np.asarray(arm_q, float)), dtype=torch.float32)

    def policy(env):
        a = torch.zeros(env.num_envs, 10)
        a[:, 3] = R.height_to_action(height)
        a[:, 4:] = arm
        return a

    return policy


def test_contract_shapes_and_reward_groups(make):
    env = make("box_push", num_envs=6)
    obs = env.get_observations()
    assert set(obs.keys()) == {"policy", "critic"}
    assert obs["policy"].shape == (6, 42) and obs["critic"].shape == (6, 53)
    assert env.num_actions == 10 and env.group_names == ("task", "exploration", "regularisation")
    assert env.max_episode_length == 1000
    g = torch.Generator().manual_seed(0)
    env.set_group_weights(torch.tensor([1.0, 0.0, 0.0]))
    _, rew, dones, ex = env.step(torch.rand(6, 10, generator=g) * 2 - 1)
    assert ex["reward_groups"].shape == (6, 3) and ex["time_outs"].dtype == torch.bool
    assert torch.allclose(rew, ex["reward_groups"][:, 0])
    # group sums are the weighted terms x dt
    terms = torch.from_numpy(np.stack([t.func(env, **t.params) for t in env.reward_terms], 1))
    want = torch.zeros(6, 3, dtype=torch.float64).index_add_(1, env.term_groups, terms * env.term_weights * 0.02)
    assert torch.allclose(ex["reward_groups"].double(), want.float().double(), atol=1e-5)
    assert ex["reward_groups"][:, 2].le(0).all()  # regularisation: penalties only
    learner = torch.tensor([[0.2, 0.3, 0.5]], dtype=torch.float64, requires_grad=True)  # a learner's own tensor
    env.set_group_weights(learner)
    with torch.no_grad():
        learner.mul_(0)  # the env holds its own CPU float32 copy
    assert env.group_weights.dtype == torch.float32 and env.group_weights.device.type == "cpu"
    _, rew, _, ex = env.step(torch.zeros(6, 10))
    assert torch.allclose(rew, ex["reward_groups"] @ torch.tensor([0.2, 0.3, 0.5]), atol=1e-6)


def test_same_seed_same_observations_for_100_steps(make):
    def roll(seed):
        env = make("chair_transport", num_envs=5, seed=seed)
        g = torch.Generator().manual_seed(123)
        out = [env.get_observations()["critic"].clone()]
        for _ in range(100):
            obs, _, _, _ = env.step(torch.rand(5, 10, generator=g) * 2 - 1)
            out.append(obs["critic"].clone())
        return torch.stack(out)

    a, b, c = roll(3), roll(3), roll(4)
    assert torch.equal(a, b)
    assert not torch.equal(a, c)


@pytest.mark.parametrize("task", ["box_push", "chair_transport", "dishwasher_open"])
def test_a_restored_state_continues_the_same_episodes(make, task):
    """state_dict / load_state_dict (what a resumed training run uses): a second env, run
    differently and then given the first one's state, steps exactly as the first one does,
    through resets (0.5 s episodes) and a round trip through torch.save."""
    import io

    g = torch.Generator().manual_seed(5)
    acts = [torch.rand(6, 10, generator=g) * 2 - 1 for _ in range(70)]
    a = make(task, num_envs=6, seed=11, episode_length_s=0.5, sim_threads=2)  # threads as a cpu-profile run
    b = make(task, num_envs=6, seed=11, episode_length_s=0.5, sim_threads=2)
    for t in range(30):
        a.step(acts[t])
    for t in range(7):
        b.step(-acts[t])
    buf = io.BytesIO()
    torch.save(a.state_dict(), buf)
    buf.seek(0)
    b.load_state_dict(torch.load(buf, weights_only=False))
    assert torch.equal(a.get_observations()["critic"], b.get_observations()["critic"])
    ended = 0
    for t in range(30, 70):
        oa, ra, da, ea = a.step(acts[t])
        ob, rb, db, eb = b.step(acts[t])
        assert torch.equal(oa["critic"], ob["critic"]) and torch.equal(ra, rb) and torch.equal(da, db)
        assert torch.equal(ea["reward_groups"], eb["reward_groups"]) and ea["log"] == eb["log"]
        for k, v in ea["episodes"].items():  # completion time is NaN where the goal was never reached
            w = eb["episodes"][k]
            assert torch.equal(v, w) or (v.is_floating_point() and torch.allclose(v, w, rtol=0, atol=0, equal_nan=True)), k
        ended += len(ea["episodes"]["env_ids"])
    assert ended >= 6  # the window crossed episode ends (and their resets)
    with pytest.raises(ValueError, match="num_envs"):
        make(task, num_envs=3, seed=11).load_state_dict(a.state_dict())


def test_obs_history_stacks_the_last_frames_and_restarts_them_at_a_reset(make):
    """obs_history k: the policy group is the last k one-frame observations, newest first; an env
    that resets (in step, or by reset_with) starts with k copies of its new frame; the critic group,
    the physics and a restored state are as without the history."""
    g = torch.Generator().manual_seed(2)
    acts = [torch.rand(5, 10, generator=g) * 2 - 1 for _ in range(60)]
    one = make("box_push", num_envs=5, seed=4, episode_length_s=0.3)
    three = make("box_push", num_envs=5, seed=4, episode_length_s=0.3, obs_history=3)
    cur = one.get_observations()["policy"]
    assert three.get_observations()["policy"].shape == (5, 126)
    want = cur[:, None].repeat(1, 3, 1)  # (env, frame, 42), kept by hand from the one-frame env
    assert torch.equal(three.get_observations()["policy"], want.reshape(5, -1))
    resets = 0
    for t, a in enumerate(acts[:40]):
        o1, r1, d1, _ = one.step(a)
        o3, r3, d3, _ = three.step(a)
        assert torch.equal(o1["critic"], o3["critic"]) and torch.equal(r1, r3) and torch.equal(d1, d3)
        want = torch.cat([o1["policy"][:, None], want[:, :-1]], dim=1)
        done = d1.bool()
        want[done] = o1["policy"][done, None]
        resets += int(done.sum())
        assert torch.equal(o3["policy"], want.reshape(5, -1)), t
        if t == 20:
            assert not torch.equal(want[:, 0], want[:, 2])  # frames differ mid-episode
    assert resets >= 10
    o1, o3 = one.reset_with(torch.tensor([1])), three.reset_with(torch.tensor([1]))
    want[1] = o1["policy"][1, None]
    assert torch.equal(o3["policy"], want.reshape(5, -1))  # only env 1's frames restart
    b = make("box_push", num_envs=5, seed=4, episode_length_s=0.3, obs_history=3)
    b.load_state_dict(three.state_dict())
    for a in acts[40:]:
        assert torch.equal(three.step(a)[0]["policy"], b.step(a)[0]["policy"])
    with pytest.raises(ValueError, match="obs_history"):
        make("box_push", num_envs=5, seed=4, obs_history=2).load_state_dict(three.state_dict())


def test_forced_nan_resets_that_env_only(make, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its instability warning to ./MUJOCO_LOG.TXT
    a, b = make("box_push", num_envs=4, seed=7), make("box_push", num_envs=4, seed=7)
    zero = torch.zeros(4, 10)
    for _ in range(5):
        a.step(zero), b.step(zero)
    a.state[2, a.info.s_qpos + a.info.obj_qpos[0]] = np.nan
    oa, _, da, exa = a.step(zero)
    ob, _, db, _ = b.step(zero)
    assert exa["log"]["Physics/resets"] == 1.0 and a.physics_resets_total == 1
    assert da.tolist() == [0, 0, 1, 0] and exa["time_outs"].tolist() == [False, False, True, False]
    assert len(exa["episodes"]["env_ids"]) == 0  # an aborted episode is not an outcome
    assert a.episode_length_buf[2] == 0 and torch.isfinite(oa["critic"]).all()
    keep = [0, 1, 3]
    assert torch.equal(oa["critic"][keep], ob["critic"][keep])


def test_randomisation_writes_each_envs_model(make):
    env = make("box_push", num_envs=6, seed=1)
    g = env.info.object_geoms
    fr = np.array([m.geom_friction[g[0], 0] for m in env.models])
    mass = np.array([m.body_mass[env.info.object_bodies].sum() for m in env.models])
    base = np.array([m.body_mass[env.info.base_body] for m in env.models])
    assert len(set(fr.round(6))) == 6 and ((fr >= 0.2) & (fr <= 1.5)).all()
    assert np.allclose(mass, env.obj_mass.numpy()) and ((mass >= 2.0) & (mass <= 4.0)).all()
    assert (np.abs(base - 50.0) <= 5.0).all() and len(set(base.round(6))) == 6
    assert np.allclose(fr, env.obj_friction.numpy())
    # goals within the 2 m disk, robot starts clear of the object
    assert (env.goal[:, :2].norm(dim=1) <= 2.0).all()
    assert not env.contact.any()


def test_do_nothing_is_missed_contact_at_time_limit(make):
    env = make("box_push", num_envs=3, episode_length_s=1.0)
    env.reset_with(None, goals=torch.tensor([[1.5, 0.0], [0.0, -1.0], [-1.2, 0.3]]))
    ended = run(env, hold(P.default_arm, P.nominal_height), 50)
    assert len(ended) == 1 and ended[0][0] == 49
    ep = ended[0][1]
    assert sorted(ep["env_ids"].tolist()) == [0, 1, 2]
    assert [OUTCOMES[o] for o in ep["outcome"].tolist()] == ["missed_contact"] * 3
    assert (ep["displacement"] < 0.01).all() and torch.isnan(ep["completion_time"]).all()


def push_policy(goal_xy):
    """Hook in front of the base at box height; drive through the box towards the goal, then stop."""
    arm = torch.tensor(R.arm_to_action(np.asarray(P.default_arm)), dtype=torch.float32)

    def policy(env):
        n = env.num_envs
        rel = env.obj_pos[:, :2] - env.base_pos[:, :2]
        c, s = torch.cos(env.base_yaw), torch.sin(env.base_yaw)
        lateral = -s * rel[:, 0] + c * rel[:, 1]
        to_goal = env.goal[:, :2] - env.obj_pos[:, :2]
        yaw_des = torch.atan2(to_goal[:, 1], to_goal[:, 0])
        yerr = torch.atan2(torch.sin(yaw_des - env.base_yaw), torch.cos(yaw_des - env.base_yaw))
        go = to_goal.norm(dim=1) > 0.05
        a = torch.zeros(n, 10)
        a[:, 0] = torch.where(go, 0.35, 0.0)
        a[:, 1] = torch.where(go, (2.0 * lateral).clamp(-1, 1), 0.0).float()
        a[:, 2] = torch.where(go, (2.0 * yerr).clamp(-1, 1), 0.0).float()
        a[:, 3] = R.height_to_action(P.nominal_height)  # the default pose's hook is 0.2 m high there
        a[:, 4:] = arm
        return a

    return policy


def test_scripted_hook_push_brings_box_to_goal_success(make):
    env = make("box_push", num_envs=2, episode_length_s=6.0)
    n = 2
    env.reset_with(None, goals=torch.tensor([[1.0, 0.0], [1.0, 0.0]]), robot_pose=torch.tensor([[-1.35, 0.0, 0.0]] * n),
                   object_yaw=torch.zeros(n), arm_q=torch.tensor([P.default_arm] * n), friction=torch.full((n,), 0.5),
                   mass=torch.full((n,), 3.0))
    # the hook, not the base, is what reaches the box: the exploration target is on its back face
    ended = run(env, push_policy(None), 300)
    assert first_outcomes(ended, n) == ["success", "success"]
    ep = ended[0][1]
    assert (ep["final_distance"] < 0.2).all() and (ep["displacement"] > 0.8).all()
    assert ((ep["completion_time"] > 1.0) & (ep["completion_time"] < 6.0)).all()


def test_driving_the_base_into_the_box_is_collision(make):
    env = make("box_push", num_envs=2, episode_length_s=6.0)
    tucked = [0.0, -1.2, 2.6, 0.0, 0.0, 0.0]  # arm folded up: nothing ahead of the base but the torso
    env.reset_with(None, goals=torch.tensor([[2.0, 0.0]] * 2), robot_pose=torch.tensor([[-1.2, 0.0, 0.0]] * 2),
                   object_yaw=torch.zeros(2), arm_q=torch.tensor([tucked] * 2))
    base = hold(tucked, P.nominal_height)

    def policy(env):
        a = base(env)
        a[:, 0] = 0.5
        return a

    ended = run(env, policy, 200)
    assert first_outcomes(ended, 2) == ["collision", "collision"]
    assert ended[0][0] < 199  # terminated at once, not at the time limit


def test_base_contact_penalise_goes_on_costs_regularisation_and_is_still_collision(sim_assets):
    """``base_contact: penalise``: the drive into the box does not end the episode; each contact step
    costs the penalty in the regularisation group; the episode still ends as ``collision``."""
    import copy

    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    cfg = copy.deepcopy(cfg)
    cfg.tasks["box_push"].base_contact, cfg.tasks["box_push"].base_contact_penalty = "penalise", 2.0
    env = make_env("box_push", cfg, 2, 0, assets_root=root, episode_length_s=3.0)
    assert not env.terminate_on_contact
    term = env.term_names.index("base_contact")
    tucked = [0.0, -1.2, 2.6, 0.0, 0.0, 0.0]
    env.reset_with(None, goals=torch.tensor([[2.0, 0.0]] * 2), robot_pose=torch.tensor([[-1.2, 0.0, 0.0]] * 2),
                   object_yaw=torch.zeros(2), arm_q=torch.tensor([tucked] * 2))
    base = hold(tucked, P.nominal_height)
    contact_steps, ended = 0, []
    for t in range(150):
        a = base(env)
        a[:, 0] = 0.5
        _, _, dones, ex = env.step(a)
        if len(ex["episodes"]["env_ids"]):
            ended.append((t, ex["episodes"]))
        c = env.contact.clone()
        if c.any() and not dones.any():
            contact_steps += 1
            terms = env._rewards.rows(env, env.reward_terms)
            assert np.allclose(terms[term], c.numpy().astype(float))
            assert torch.equal(ex["reward_groups"][c, 2] <= -2.0 + 1e-3, torch.ones(int(c.sum()), dtype=torch.bool))
    assert contact_steps > 5  # the base stayed against the box, and the episodes went on
    assert ended and ended[0][0] == 149  # the time limit, not the contact, ended them
    assert first_outcomes(ended, 2) == ["collision", "collision"]
    env.close()


def test_large_push_tips_a_chair(make, sim_assets):
    from cgx.assets.library import load_set

    names = [a.name for a in load_set(sim_assets[1], "chairs-procedural")]
    env = make("chair_transport", num_envs=len(names), objects=names, episode_length_s=6.0)
    n = env.num_envs
    high = [0.0, -0.6, 1.9, 0.0, -1.2, 0.0]  # hook ~0.6 m high, ~0.9 m ahead
    env.reset_with(None, goals=torch.tensor([[2.0, 0.0]] * n), object_yaw=torch.zeros(n),
                   robot_pose=torch.stack([-env.obj_radius - 1.05, torch.zeros(n), torch.zeros(n)], 1),
                   arm_q=torch.tensor([high] * n), friction=torch.full((n,), 1.5), mass=torch.full((n,), 2.0))
    base = hold(high, P.height_range[1])

    def policy(env):
        a = base(env)
        a[:, 0] = 1.0  # full speed into the chair's upper part
        return a

    ended = run(env, policy, 100)
    assert first_outcomes(ended, n) == ["tipover"] * n
    assert (ended[0][1]["max_tilt"] > 35.0).all()


def test_dishwasher_door_opens_when_handle_is_pulled(sim_assets):
    from cgx.assets.library import load_set
    from cgx.sim import scene

    asset = load_set(sim_assets[1], "dishwasher")[0]
    m = scene.compile_scene(asset.xml_path)
    d = mujoco.MjData(m)
    d.qpos[:] = scene.default_state(m)[1 : 1 + m.nq]
    d.qpos[m.jnt_qposadr[m.joint("base_x").id]] = 5.0  # robot out of the way
    mujoco.mj_forward(m, d)
    hinge = m.jnt_qposadr[m.joint("door_hinge").id]
    door, handle = m.body("door").id, m.geom("handle").id
    front = scene.door_front(m)
    j = m.joint("door_hinge").id
    for _ in range(400):  # 2 s pulling the handle with 40 N along its arc (towards the front)
        tangent = np.cross(d.xaxis[j], d.geom_xpos[handle] - d.xanchor[j])
        tangent *= np.sign(tangent[:2] @ front) / np.linalg.norm(tangent)
        d.qfrc_applied[:] = 0
        mujoco.mj_applyFT(m, d, 40.0 * tangent, np.zeros(3), d.geom_xpos[handle], door, d.qfrc_applied)
        mujoco.mj_step(m, d)
    d.qfrc_applied[:] = 0
    assert d.qpos[hinge] > 1.4
    for _ in range(400):  # released: the spring closes it again
        mujoco.mj_step(m, d)
    assert d.qpos[hinge] < 0.3


def test_dishwasher_env_records_joint_limit_fraction(make):
    env = make("dishwasher_open", num_envs=2, episode_length_s=0.2)
    assert env.goal[:, 2].max() < 0.3 and (env.goal_err.norm(dim=1) > 0.5).all()  # goal = handle with the door open
    arm = list(P.default_arm)
    arm[1] = P.joint_ranges[1][0]  # one joint at its limit: 1/6 of the arm near a limit
    env.reset_with(None, arm_q=torch.tensor([arm] * 2))  # starts there, and is held there
    ended = run(env, hold(arm, P.nominal_height), 10)
    ep = ended[0][1]
    assert "joint_limit_fraction" in ep
    assert ep["joint_limit_fraction"].min() >= 1 / 6 - 1e-6 and ep["joint_limit_fraction"].max() <= 1.0
    assert [OUTCOMES[o] for o in ep["outcome"].tolist()] == ["missed_contact"] * 2
    assert torch.allclose(ep["steps_near_limit"], torch.ones(2))  # every step has that joint near its limit
    assert (ep["door_angle_max"] >= ep["door_angle_final"]).all() and (ep["door_angle_max"] < 5.0).all()  # shut


def test_dishwasher_records_the_largest_door_angle_of_the_episode(make):
    env = make("dishwasher_open", num_envs=2, episode_length_s=0.1)
    hinge = env.info.s_qpos + env.info.obj_qpos[0]
    env.state[:, hinge] = [0.5, 1.0]  # doors swung open by hand: the spring shuts them over the steps
    env._update_derived()
    ended = run(env, hold(list(P.default_arm), P.nominal_height), 5)
    ep = ended[0][1]
    assert torch.allclose(ep["door_angle_max"], torch.tensor([28.65, 57.30]), atol=1.0)
    assert (ep["door_angle_final"] < ep["door_angle_max"]).all()


@pytest.mark.parametrize("task", ["chair_transport", "dishwasher_open"])
def test_observations_are_the_state_in_the_base_frame(make, task):
    """The observation groups against the env's torch attributes, rotated by the base yaw here."""
    env = make(task, num_envs=4, seed=2)
    g = torch.Generator().manual_seed(5)
    for _ in range(15):
        obs, *_ = env.step(torch.rand(4, 10, generator=g) * 2 - 1)
    c, s = torch.cos(env.base_yaw), torch.sin(env.base_yaw)

    def base(v):
        return torch.stack([c * v[:, 0] + s * v[:, 1], c * v[:, 1] - s * v[:, 0], v[:, 2]], 1)

    pol, cri = obs["policy"].double(), obs["critic"].double()
    assert pol.shape == (4, 42) and cri.shape == (4, 53) and torch.equal(obs["policy"], obs["critic"][:, :42])
    close = lambda a, b: torch.testing.assert_close(a, b.double(), atol=2e-6, rtol=1e-6)  # noqa: E731  (float32)
    close(pol[:, 0:6], env.arm_q - env.arm_q_default)
    close(pol[:, 15:18], base(env.base_lin_vel))
    close(pol[:, 20:30], env.actions)
    close(pol[:, 30:33], base(env.obj_pos - env.base_pos))
    close(pol[:, 39:42], base(env.goal_err))
    close(cri[:, 42:45], base(env.obj_vel))
    close(cri[:, 48:51], base(env.target_pos - env.base_pos))
    close(cri[:, 51:53], torch.stack([env.obj_mass, env.obj_friction], 1))


def test_arm_kinematics_match_mujoco(sim_assets):
    from cgx.assets.library import load_set
    from cgx.sim import kinematics as K
    from cgx.sim import scene

    m = scene.compile_scene(load_set(sim_assets[1], "boxes")[0].xml_path)
    info = scene.scene_info(m)
    d = mujoco.MjData(m)
    fk = K.ArmFK(m)
    rng = np.random.default_rng(0)
    for _ in range(10):
        d.qpos[info.arm_qpos] = rng.uniform(-2, 2, 6)
        d.qpos[info.base_qpos] = [rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3), rng.uniform(0.35, 0.6)]
        mujoco.mj_forward(m, d)
        b = d.qpos[info.base_qpos]
        got = K.arm_site_rows(fk, np.array([[b[0]], [b[1]], [b[3]]]), np.array([b[2]]), d.qpos[info.arm_qpos][:, None])
        assert np.allclose(got[:, 0], d.site_xpos[m.site("ee").id], atol=1e-12)


def test_thread_count_does_not_change_results(make):
    a = make("chair_transport", num_envs=6, seed=4, sim_threads=1)
    b = make("chair_transport", num_envs=6, seed=4, sim_threads=2)
    g = torch.Generator().manual_seed(9)
    for _ in range(20):
        act = torch.rand(6, 10, generator=g) * 2 - 1
        oa, ra, _, _ = a.step(act)
        ob, rb, _, _ = b.step(act)
    assert torch.equal(oa["critic"], ob["critic"]) and torch.equal(ra, rb)


def test_hook_opening_catches_a_6cm_leg(sim_assets):
    from cgx.assets.library import load_set
    from cgx.sim import scene

    m = scene.compile_scene(load_set(sim_assets[1], "boxes")[0].xml_path)
    shaft, tip = m.geom("hook_shaft"), m.geom("hook_tip")
    # the J's inner gap: distance between the shaft's and the tip's axes minus their radii
    gap = abs(m.geom_pos[shaft.id][2] - m.geom_pos[tip.id][2]) - m.geom_size[shaft.id][0] - m.geom_size[tip.id][0]
    assert 0.06 <= gap <= 0.09
    # reach: shoulder pitch axis to the hook's end, about 1 m
    assert 0.9 <= R.reach() <= 1.1


def test_rollout_backend_groups_are_contiguous_runs_of_one_structure(make):
    """Backend ``rollout``: one mujoco.rollout call per run of structurally identical models (MuJoCo
    does not check that the models of one call match), together covering every env once."""
    from cgx.sim import scene as S

    env = make("chair_transport", num_envs=12)
    groups = env.physics.groups
    assert [g[0] for g in groups] == [0] + [g[1] for g in groups[:-1]] and groups[-1][1] == env.num_envs
    sigs = [S.scene_info(m).signature for m in env.physics.models]
    for s, e, models, datas in groups:
        assert len({repr(x) for x in sigs[s:e]}) == 1 and models == env.physics.models[s:e]
    assert len({repr(sigs[g[0]]) for g in groups}) == len(groups)  # a structure is one group, not split
    assert env.state is env.physics.state and env.ctrl is env.physics.ctrl  # the env works on the backend's buffers


def test_an_env_checkpoint_from_before_the_door_statistics_loads(make):
    """Checkpoints saved before ``near_limit_steps`` and ``door_max`` existed resume with zeros."""
    env = make("dishwasher_open", num_envs=2)
    env.step(torch.zeros(2, 10))
    state = env.state_dict()
    for k in ("near_limit_steps", "door_max"):
        del state["buffers"][k]
    env._np["door_max"][:] = 1.0
    env.load_state_dict(state)
    assert (env._np["door_max"] == 0.0).all() and (env._np["near_limit_steps"] == 0.0).all()


def test_the_rollout_backend_has_the_physics_interface(make):
    """Everything the env uses of a backend is on cgx.sim.physics.Physics (a second backend
    implements exactly that)."""
    import inspect

    from cgx.sim.physics import Physics

    env = make("box_push", num_envs=2)
    wanted = {n for n, _ in inspect.getmembers(Physics) if not n.startswith("_")} | set(Physics.__annotations__)
    missing = [n for n in wanted if not hasattr(env.physics, n)]
    assert not missing
    n, k = env.num_envs, env.physics.substeps
    assert env.physics.state.shape == (n, env.physics.nstate) and env.physics.ctrl.shape == (n, k, env.physics.nu)
    assert env.physics.sens_out.shape == (n, k, env.physics.nsens)
