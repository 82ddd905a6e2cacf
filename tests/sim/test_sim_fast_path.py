"""The env's fast paths give exactly what the reference functions give (not merely close values).

- the reward terms give the same values on the CPU env's numpy rows and on torch tensors, for every
  params dict the tasks and the tuning options use; a term of one's own may return torch;
- the numpy-rows kinematics (arm FK on row pairs, norms, quaternion products with a fixed factor,
  Rodrigues from precomputed parts) == the one-op-per-row / torch versions;
- reset sampling (one generator call, batched trig) == plain torch sampling one call at a time;
- the outcome classification alike on numpy arrays and torch tensors.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from cgx.sim.managers.rewards import RewardEvaluator, reward_terms
from cgx.sim.mdp import events, observations, outcomes, rewards
from cgx.sim.mdp.ops import TORCH
from cgx.sim.tasks.spec import RewardTerm

# every params dict the tasks use (task files) plus the shorthands' (cgx.sim.tasks.spec.SHORTHANDS)
VARIANTS = [
    ("object_velocity_to_goal", rewards.object_velocity_to_goal, {"max_speed": 1.0}),
    ("object_velocity_to_goal", rewards.object_velocity_to_goal, {"max_speed": 1.0, "min_speed": 0.0}),
    ("object_velocity_to_goal", rewards.object_velocity_to_goal, {"max_speed": 0.5, "min_speed": -0.2}),
    ("object_position_tracking", rewards.object_position_tracking, {"std": 1.0}),
    ("object_position_tracking", rewards.object_position_tracking, {"std": 1.0, "relative": True}),
    ("object_position_tracking", rewards.object_position_tracking, {"std": 0.7, "relative": False}),
    ("ee_contact_tracking", rewards.ee_contact_tracking, {"std": 0.5}),
    ("ee_contact_tracking", rewards.ee_contact_tracking, {"std": 0.5, "sharp_std": 0.1}),
    ("ee_contact_tracking", rewards.ee_contact_tracking, {"std": 0.5, "sharp_std": None}),
    ("base_action_rate", rewards.action_rate, {"dims": slice(0, 4)}),
    ("arm_action_rate", rewards.action_rate, {"dims": slice(4, 10)}),
    ("some_action_rate", rewards.action_rate, {"dims": [0, 3, 7]}),
    ("hook_height", rewards.hook_height, {"min_height": 0.15}),
    ("action_limits", rewards.action_limits, {}),
    ("failure_termination", rewards.failure_termination, {}),
]


def _roll(env, steps, seed=0, scale=2.4):
    g = torch.Generator().manual_seed(seed)
    for _ in range(steps):  # actions beyond [-1, 1] too, so action_limits is not all zeros
        env.step(torch.rand(env.num_envs, 10, generator=g) * scale - scale / 2)


def torch_view(env):
    """The env as a device env presents itself to the terms: its rows and buffers as torch tensors,
    the distances computed in torch, ``ops`` torch's."""
    t = torch.from_numpy
    rows = {k: t(np.ascontiguousarray(v)) for k, v in env.rows.items() if v is not None}
    return SimpleNamespace(
        ops=TORCH, rows=rows,
        buffers={k: t(env.buffers[k]) for k in ("act", "prev", "raw", "goal_dist0", "obj_mass", "obj_friction")},
        yaw_cs_rows=tuple(t(x) for x in env.yaw_cs_rows), arm_q_default_col=t(env.arm_q_default_col),
        gravity_col=t(env.gravity_col), episode_length_row=t(env.episode_length_row.copy()),
        max_episode_length=env.max_episode_length,
        contact_row=t(env.contact_row), kind=env.kind, terminate_on_contact=env.terminate_on_contact,
        terminate_on_tipover=env.terminate_on_tipover, max_tilt_deg=env.max_tilt_deg,
        goal_distance=lambda: rows["err"].T.contiguous().norm(dim=1),
        ee_target_distance=lambda: (rows["ee"] - rows["target"]).T.contiguous().norm(dim=1))


@pytest.mark.parametrize("task", ["box_push", "chair_transport", "dishwasher_open"])
def test_reward_terms_give_the_same_values_on_numpy_rows_and_torch_tensors(make, task):
    """Each term is written once, against ``env.ops``: on the CPU env's numpy rows and on torch
    tensors (what a device env holds) it gives the same numbers, for every params dict the tasks
    and the tuning options use."""
    env = make(task, num_envs=6, seed=3, episode_length_s=0.3)  # resets happen within the roll
    terms = [RewardTerm(n, f, 1.0, "task", dict(p)) for n, f, p in VARIANTS]
    for _ in range(6):
        _roll(env, 4)
        got = reward_terms(env, terms)
        tv = torch_view(env)
        want = torch.stack([t.func(tv, **t.params) for t in terms], dim=1).to(torch.float64)
        assert torch.equal(got, want), [t.name for t, ok in zip(terms, (got == want).all(0)) if not ok]
        assert got[:, [n == "action_limits" for n, _, _ in VARIANTS].index(True)].gt(0).any()  # not all zeros


@pytest.mark.parametrize("task", ["box_push", "dishwasher_open"])
def test_observation_and_termination_terms_give_the_same_values_on_torch_tensors(make, task):
    from cgx.sim.mdp import observations as O
    from cgx.sim.mdp import terminations as T

    env = make(task, num_envs=6, seed=3, episode_length_s=0.3)
    _roll(env, 5)
    tv = torch_view(env)
    for f in O.POLICY + O.CRITIC_EXTRA:
        a, b = f(env), f(tv)
        a = [a] if isinstance(a, np.ndarray) and a.ndim == 1 else list(a)
        b = [b] if isinstance(b, torch.Tensor) and b.ndim == 1 else list(b)
        assert len(a) == len(b) and all(np.array_equal(np.broadcast_to(x, np.shape(y)), y.numpy())
                                        for x, y in zip(a, b)), f.__name__
    assert np.array_equal(T.base_object_contact(env), T.base_object_contact(tv).numpy())
    assert np.array_equal(T.object_tipped(env, 35.0), T.object_tipped(tv, 35.0).numpy())
    assert np.array_equal(T.time_out(env), T.time_out(tv).numpy())


def test_a_term_of_ones_own_may_return_torch(make):
    env = make("box_push", num_envs=4, seed=1)
    _roll(env, 3)
    calls = []

    def custom(env, k: float = 2.0):
        calls.append(k)
        return env.obj_pos[:, 0] * k  # the env's torch (N, 3) attributes

    terms = [RewardTerm("custom", custom, 1.0, "task", {"k": 3.0}),
             RewardTerm("hook", rewards.hook_height, 1.0, "task", {"min_height": 0.2})]
    got = reward_terms(env, terms)
    assert calls == [3.0]
    assert torch.equal(got[:, 0], env.obj_pos[:, 0] * 3.0)
    assert np.array_equal(got[:, 1].numpy(), rewards.hook_height(env, min_height=0.2))


def test_params_edited_on_a_live_env_are_followed(make):
    """Tuning code may edit params after construction: every step calls the term with its params."""
    env = make("box_push", num_envs=4, seed=2)
    _roll(env, 3)
    ev = RewardEvaluator()
    t = RewardTerm("v", rewards.object_velocity_to_goal, 1.0, "task", {"max_speed": 1.0})
    a = ev.rows(env, [t]).copy()  # (the evaluator reuses its buffer)
    t.params["max_speed"] = 0.05
    b = ev.rows(env, [t]).copy()
    assert np.array_equal(a[0], rewards.object_velocity_to_goal(env, max_speed=1.0))
    assert np.array_equal(b[0], rewards.object_velocity_to_goal(env, max_speed=0.05)) and np.abs(b).max() <= 0.05


def test_arm_fk_on_row_pairs_equals_one_op_per_row(sim_assets):
    from cgx.assets.library import load_set
    from cgx.sim import kinematics as K
    from cgx.sim import scene

    m = scene.compile_scene(load_set(sim_assets[1], "boxes")[0].xml_path)
    fk = K.ArmFK(m)
    rng = np.random.default_rng(0)
    base, yaw, q = rng.normal(size=(3, 300)), rng.uniform(-4, 4, 300), rng.uniform(-3, 3, (6, 300))
    # the chain one row per op (the previous implementation), as the reference
    c, s = np.cos(q), np.sin(q)
    cb, sb, ca, sa = np.cos(q[1] + q[2]), np.sin(q[1] + q[2]), np.cos(q[1]), np.sin(q[1])
    vx, vy, vz = fk.l5 + fk.sx, -fk.sz * s[5], fk.sz * c[5]
    ux, uz = c[4] * vx + s[4] * vz, -s[4] * vx + c[4] * vz
    wx, wy, wz = ux + fk.lf, c[3] * vy - s[3] * uz, s[3] * vy + c[3] * uz
    px, pz = cb * wx + sb * wz + fk.l1 * ca, -sb * wx + cb * wz - fk.l1 * sa
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(yaw + q[0]), np.sin(yaw + q[0])
    mt = fk.mount
    want = np.stack([base[0] + cy * mt[0] - sy * mt[1] + cp * px - sp * wy,
                     base[1] + sy * mt[0] + cy * mt[1] + sp * px + cp * wy, base[2] + (mt[2] + fk.sh) + pz])
    got, gcy, gsy = K.arm_site_yaw_rows(fk, base, yaw, q)
    assert np.array_equal(got, want) and np.array_equal(gcy, cy) and np.array_equal(gsy, sy)
    # and that it is the arm's kinematics, MuJoCo's own: tests/sim/test_sim_env.py


def test_rows_kinematics_helpers_are_exact():
    from cgx.sim import kinematics as K

    rng = np.random.default_rng(1)
    for n in (1, 3, 7, 64, 256, 257):
        v = rng.normal(size=(3, n)) * np.exp(rng.normal(size=(1, n)) * 2)
        assert np.array_equal(K.norm_rows(v), torch.from_numpy(v.T.copy()).norm(dim=1).numpy())
        assert np.array_equal(K.norm_rows(v[:2]), torch.from_numpy(v.T.copy())[:, :2].norm(dim=1).numpy())
        a, b = rng.normal(size=(4, n)), rng.normal(size=(4, n))
        assert np.array_equal(K.quat_mul_const_rows(a[0], a[1:], K.quat_mul_terms(b)), K.quat_mul_rows(a, b))
        k = rng.normal(size=(3, n))
        k /= np.linalg.norm(k, axis=0)
        ang, w = rng.uniform(-3, 3, n), rng.normal(size=(3, n))
        old = w * np.cos(ang) + np.stack([k[1] * w[2] - k[2] * w[1], k[2] * w[0] - k[0] * w[2], k[0] * w[1] - k[1] * w[0]]) \
            * np.sin(ang) + k * ((k * w).sum(axis=0) * (1 - np.cos(ang)))
        assert np.array_equal(K.rotate_about_rows(k, ang, w), old)
        # two vectors per env in one pass (the door's handle and target)
        two = np.stack([w, v], axis=1)
        both = K.rotate_about_parts_rows(k[:, None], np.cos(ang), np.sin(ang), two, *K.rodrigues_parts_rows(k[:, None], two))
        assert np.array_equal(both[:, 0], K.rotate_about_rows(k, ang, w)) and np.array_equal(both[:, 1], K.rotate_about_rows(k, ang, v))
        q = a / np.linalg.norm(a, axis=0)
        assert np.array_equal(K.quat_rotate_rows(q[:, None], two)[:, 1], K.quat_rotate_rows(q, v))
        qq = q * q
        assert np.array_equal(K.tilt_deg_rows(q, qq), K.tilt_deg_rows(q))
        yaw0 = (np.ones(q.shape[1]), np.zeros(q.shape[1]))
        with_qq = observations.object_orientation(SimpleNamespace(rows={"quat": q, "qq": qq}, yaw_cs_rows=yaw0))
        without = observations.object_orientation(SimpleNamespace(rows={"quat": q, "qq": None}, yaw_cs_rows=yaw0))
        assert all(np.array_equal(x, y) for x, y in zip(with_qq, without))


def _uniform(lo, hi, n, gen):
    return lo + (hi - lo) * torch.rand(n, generator=gen, dtype=torch.float64)


def _goals_in_disk(centre, radius, gen):
    n = centre.shape[0]
    r = radius * torch.sqrt(torch.rand(n, generator=gen, dtype=torch.float64))
    a = 2 * math.pi * torch.rand(n, generator=gen, dtype=torch.float64)
    return centre + torch.stack([r * torch.cos(a), r * torch.sin(a)], dim=1)


def _robot_near_object(n, clearance, gen, spread, yaw_noise, bearing, bearing_centre=None):
    dist = clearance + spread * torch.rand(n, generator=gen, dtype=torch.float64)
    bear = bearing[0] + (bearing[1] - bearing[0]) * torch.rand(n, generator=gen, dtype=torch.float64)
    if bearing_centre is not None:
        bear = bear + bearing_centre
    x, y = dist * torch.cos(bear), dist * torch.sin(bear)
    yaw = bear + math.pi + yaw_noise * (2 * torch.rand(n, generator=gen, dtype=torch.float64) - 1)
    return x, y, torch.atan2(torch.sin(yaw), torch.cos(yaw))


def _choose(k, gen):
    return (torch.rand(k.shape[0], generator=gen, dtype=torch.float64) * k).long().clamp_max(k - 1)


def _reference_reset(env, n, gen):
    """What reset_with samples, drawn one torch call at a time in plain torch (how a reset was
    first written, before its draws were batched): goal xy, base x/y/yaw, arm q, contact index,
    friction, mass, base mass."""
    ro, rr = env.spec.events["reset_object"].params, env.spec.events["reset_robot"].params
    fr, ms = env.spec.events["randomize_friction"].params, env.spec.events["randomize_mass"].params
    out = {}
    if env.kind == "free":
        yaw = _uniform(-math.pi, math.pi, n, gen)
        out["obj_quat_wz"] = torch.stack([torch.cos(yaw / 2), torch.sin(yaw / 2)], 1)
        out["goal"] = gxy = _goals_in_disk(torch.zeros(n, 2, dtype=torch.float64), ro["goal_radius"], gen)
        clearance = env.obj_radius[:n] + rr["clearance"]
        bearing, centre = (-math.pi, math.pi), None
        if rr["behind_deg"] is not None:
            half = math.radians(rr["behind_deg"])
            bearing, centre = (-half, half), torch.atan2(gxy[:, 1], gxy[:, 0]) + math.pi
        bx, by, byaw = _robot_near_object(n, clearance, gen, rr["spread"], rr["yaw_noise"], bearing, centre)
    else:
        fa = torch.atan2(env.door_front[:n, 1], env.door_front[:n, 0])
        clearance = env.obj_radius[:n] + env.door_len[:n] + 0.45
        bx, by, byaw = _robot_near_object(n, clearance, gen, rr["spread"], rr["yaw_noise"], (0.0, 0.0))
        rot = torch.stack([torch.cos(fa), torch.sin(fa)], dim=1)
        bx, by = bx * rot[:, 0] - by * rot[:, 1], bx * rot[:, 1] + by * rot[:, 0]
        byaw = torch.atan2(torch.sin(byaw + fa), torch.cos(byaw + fa))
    out["base"] = torch.stack([bx, by, byaw], 1)
    q = env.arm_q_default + rr["arm_noise"] * (2 * torch.rand(n, 6, generator=gen, dtype=torch.float64) - 1)
    out["arm"] = torch.maximum(torch.minimum(q, env.arm_range[:, 1]), env.arm_range[:, 0])
    out["contact"] = _choose(env.npoints[:n], gen)
    out["friction"] = _uniform(*fr["range"], n, gen)
    out["mass"] = _uniform(*ms["range"], n, gen)
    out["base_mass"] = env.base_mass0 + _uniform(-ms["base_mass_delta"], ms["base_mass_delta"], n, gen)
    return out


@pytest.mark.parametrize("task, behind", [("box_push", None), ("box_push", 30.0), ("dishwasher_open", None)])
def test_reset_samples_exactly_what_the_events_functions_draw(make, task, behind):
    env = make(task, num_envs=12, seed=4)
    if behind is not None:
        env.spec.events["reset_robot"].params["behind_deg"] = behind  # robot_start: behind (the goal first, then the robot's bearing)
    n = 10  # more than a SIMD vector: torch's vectorised and scalar paths round some functions differently
    gen = torch.Generator()
    gen.set_state(env.gen.get_state())
    want = _reference_reset(env, n, gen)
    env.reset_with(torch.arange(n))
    info, st = env.info, torch.from_numpy(env.state[:n])
    b = info.s_qpos + info.base_qpos
    assert torch.equal(st[:, b[:3]], want["base"])
    assert torch.equal(st[:, info.s_qpos + info.arm_qpos], want["arm"])
    assert torch.equal(env.target_idx[:n], want["contact"])
    assert torch.equal(env.obj_friction[:n], want["friction"]) and torch.equal(env.obj_mass[:n], want["mass"])
    base_mass = torch.tensor([m.body_mass[info.base_body] for m in env.models[:n]], dtype=torch.float64)
    assert torch.equal(base_mass, env.base_mass0 * (want["base_mass"] / env.base_mass0))
    if env.kind == "free":
        assert torch.equal(env.goal[:n, :2], want["goal"])
        oq = info.s_qpos + info.obj_qpos
        assert torch.equal(st[:, [oq[3], oq[6]]], want["obj_quat_wz"])
    assert torch.equal(env.gen.get_state(), gen.get_state())  # and it drew no more and no fewer numbers


def test_outcomes_classify_numpy_and_torch_alike():
    rng = np.random.default_rng(0)
    final, disp = rng.uniform(0, 0.5, 400), rng.uniform(0, 0.5, 400)
    col, tip = rng.random(400) < 0.2, rng.random(400) < 0.2
    want = outcomes.classify(torch.from_numpy(final), torch.from_numpy(col), torch.from_numpy(tip), torch.from_numpy(disp))
    assert np.array_equal(outcomes.classify(final, col, tip, disp), want.numpy())
    assert set(want.tolist()) == set(range(5))


@pytest.mark.parametrize("task", ["box_push", "chair_transport", "dishwasher_open"])
def test_reset_steps_recompute_only_the_reset_columns_exactly(make, task):
    """A step's resets recompute the derived rows for the reset envs only (_update_derived_at): the
    rows, the yaw cos/sin and the observations equal a full derived pass over the new state."""
    env = make(task, num_envs=12, seed=5, episode_length_s=0.2)
    env.episode_length_buf[:] = torch.arange(12) % env.max_episode_length  # a few envs reset each step
    partial = 0
    g = torch.Generator().manual_seed(2)
    for _ in range(25):
        _, _, dones, _ = env.step(torch.rand(12, 10, generator=g) * 2 - 1)
        partial += 0 < int(dones.sum()) < 12
        rows, cs, obs = dict(env._rows), tuple(c.copy() for c in env._yaw_cs_np), env.get_observations()["critic"].clone()
        env._update_derived(with_ee=False)
        for k, v in env._rows.items():
            assert (v is None and rows[k] is None) or np.array_equal(rows[k], v), k
        if dones.any():  # the hook is dropped, to be recomputed for all envs when asked for
            assert "ee" not in rows
        assert all(np.array_equal(a, b) for a, b in zip(cs, env._yaw_cs_np))
        assert torch.equal(obs, env._compute_obs()["critic"])
    assert partial >= 10


def test_model_writes_equal_the_per_env_formula(make):
    """_write_models (values batched, views cached) writes what the per-env formula gives, into
    every reset env's own model and no other."""
    env = make("box_push", num_envs=6, seed=1)
    info, mb, bb = env.info, env.mass_bodies, env.info.base_body
    before = [(m.geom_friction.copy(), m.body_mass.copy(), m.body_inertia.copy()) for m in env.models]
    ids = np.array([4, 1])
    fr, ms, bm = np.array([0.3, 1.1]), np.array([2.5, 3.7]), np.array([20.0, 27.5])
    env._write_models(ids, fr, ms, bm)
    for i, m in enumerate(env.models):
        if i not in ids:
            assert np.array_equal(m.geom_friction, before[i][0]) and np.array_equal(m.body_mass, before[i][1])
            continue
        k = int(np.flatnonzero(ids == i)[0])
        want_f = before[i][0].copy()
        want_f[info.object_geoms, 0] = fr[k]
        scale, s = ms[k] / env.obj_mass_sum0[i], bm[k] / env.base_mass0
        want_m, want_i = before[i][1].copy(), before[i][2].copy()
        want_m[mb], want_i[mb] = env.obj_body_mass0[i] * scale, env.obj_body_inertia0[i] * scale
        want_m[bb], want_i[bb] = env.base_mass0 * s, env.base_inertia0 * s
        assert np.array_equal(m.geom_friction, want_f)
        assert np.array_equal(m.body_mass, want_m) and np.array_equal(m.body_inertia, want_i)
        assert math.isclose(float(m.body_mass[mb].sum()), ms[k])
