"""Term functions (rewards, terminations, outcomes, events) and action scaling on hand-computed values."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from cgx.sim import robot as R
from cgx.sim.mdp import events, observations, outcomes, rewards, terminations
from cgx.sim.mdp.ops import NUMPY, TORCH

T = lambda *x: torch.tensor(x, dtype=torch.float64)  # noqa: E731


class Rows(SimpleNamespace):
    """A hand-made env as the reward terms read it (``rows`` (3, N) / (N,), ``buffers``,
    ``contact_row``, the two distances, ``ops``), in numpy or, with ``torch_ops``, torch."""

    def __init__(self, torch_ops: bool = False, **kw):
        ops = TORCH if torch_ops else NUMPY
        conv = (lambda x: torch.as_tensor(np.asarray(x))) if torch_ops else np.asarray  # noqa: E731
        rows = {k: conv(v) for k, v in kw.pop("rows", {}).items()}
        buffers = {k: conv(v) for k, v in kw.pop("buffers", {}).items()}
        contact = kw.pop("contact_row", None)
        super().__init__(ops=ops, rows=rows, buffers=buffers,
                         contact_row=None if contact is None else conv(np.asarray(contact, dtype=bool)), **kw)

    def goal_distance(self):
        e = self.rows["err"]
        return (e * e).sum(0) ** 0.5

    def ee_target_distance(self):
        d = self.rows["ee"] - self.rows["target"]
        return (d * d).sum(0) ** 0.5


def rows3(*vectors):
    """(3, N) rows of N 3-vectors."""
    return np.array(vectors, dtype=np.float64).T


OPS = pytest.mark.parametrize("torch_ops", [False, True], ids=["numpy", "torch"])


def A(x):
    return np.asarray(x.numpy() if isinstance(x, torch.Tensor) else x, dtype=np.float64)


@OPS
def test_hook_height_formula_exact(torch_ops):
    z = [0.30, 0.15, 0.10, 0.0, -0.05]
    env = Rows(torch_ops, rows={"ee": np.stack([np.zeros(5), np.zeros(5), z])})
    out = rewards.hook_height(env, min_height=0.15)
    want = [0.0, 0.0, math.exp(0.05) - 1, math.exp(0.15) - 1, math.exp(0.20) - 1]
    np.testing.assert_allclose(A(out), want, atol=0, rtol=1e-15)


@OPS
def test_object_velocity_to_goal_projects_and_clips(torch_ops):
    err = rows3(*[(2.0, 0.0, 0.0)] * 4)
    vel = rows3((0.5, 0, 0), (0, 1.0, 0), (3.0, 0, 0), (-0.5, 0.2, 0))
    env = Rows(torch_ops, rows={"err": err, "vel": vel})
    np.testing.assert_allclose(A(rewards.object_velocity_to_goal(env, max_speed=1.0)), [0.5, 0.0, 1.0, -0.5])
    # min_speed=0: pushing away from the goal is not penalised (a tuning option)
    np.testing.assert_allclose(A(rewards.object_velocity_to_goal(env, max_speed=1.0, min_speed=0.0)), [0.5, 0.0, 1.0, 0.0])


@OPS
def test_position_and_contact_tracking_kernels(torch_ops):
    env = Rows(torch_ops, rows={"err": rows3((0, 0, 0), (1.0, 0, 0), (0, 2.0, 0))})
    np.testing.assert_allclose(A(rewards.object_position_tracking(env, std=1.0)), [1.0, 1 - math.tanh(1.0), 1 - math.tanh(2.0)])
    env = Rows(torch_ops, rows={"ee": np.zeros((3, 3)), "target": rows3((0, 0, 0), (0.5, 0, 0), (0, 0.6, 0.8))})
    out = A(rewards.ee_contact_tracking(env, std=0.5))
    np.testing.assert_allclose(out, [1.0, math.exp(-1.0), math.exp(-2.0)])
    # the kernel still pays at arm's length (why it was chosen)
    assert out[2] > 0.1
    mixed = A(rewards.ee_contact_tracking(env, std=0.5, sharp_std=0.1))
    np.testing.assert_allclose(mixed, [1.0, 0.5 * math.exp(-1.0) + 0.5 * math.exp(-5.0), 0.5 * math.exp(-2.0) + 0.5 * math.exp(-10.0)])


def test_sharp_contact_kernel_peaks_on_the_candidates_not_their_centre():
    """The actor does not see the sampled candidate, so it maximises the reward averaged over all of
    them. Eight candidates on a 0.3 m circle (a chair's legs and seat edges from above): the broad
    kernel alone pays best at the centre (empty space under the seat), the mixed one on a candidate."""
    ang = np.arange(8) * (math.pi / 4)
    cands = np.stack([0.3 * np.cos(ang), 0.3 * np.sin(ang), np.full(8, 0.3)])  # (3, 8)
    g = np.linspace(-0.4, 0.4, 41)
    grid = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)

    def best(**kw):
        pay = [rewards.ee_contact_tracking(Rows(rows={"ee": np.repeat(np.array([[xy[0]], [xy[1]], [0.3]]), 8, 1),
                                                      "target": cands}), **kw).mean() for xy in grid]
        x = grid[int(np.argmax(pay))]
        return float(np.linalg.norm(cands[:2].T - x, axis=1).min())  # from the best spot to the nearest candidate

    assert best(std=0.5) > 0.25  # the centre
    assert best(std=0.5, sharp_std=0.1) < 0.02  # a candidate


@OPS
def test_relative_position_tracking_is_zero_until_the_object_moves(torch_ops):
    env = Rows(torch_ops, rows={"err": rows3((1.5, 0, 0), (1.0, 0, 0), (0, 2.0, 0))}, buffers={"goal_dist0": [1.5, 1.5, 1.5]})
    out = A(rewards.object_position_tracking(env, std=1.0, relative=True))
    np.testing.assert_allclose(out, [0.0, math.tanh(1.5) - math.tanh(1.0), math.tanh(1.5) - math.tanh(2.0)], atol=1e-15)
    # same slope in d as the absolute form: they differ by a per-episode constant
    absolute = A(rewards.object_position_tracking(env, std=1.0))
    np.testing.assert_allclose(out - absolute, np.tanh(1.5) - 1.0)


@OPS
def test_failure_termination_flags_collision_and_terminating_tipover(torch_ops):
    env = Rows(torch_ops, contact_row=[True, False, False], rows={"tilt": [0.0, 40.0, 10.0]}, kind="free",
               terminate_on_tipover=True, terminate_on_contact=True, max_tilt_deg=35.0)
    assert A(rewards.failure_termination(env)).tolist() == [1.0, 1.0, 0.0]
    env.terminate_on_tipover = False  # a tilt that does not end the episode is no failure
    assert A(rewards.failure_termination(env)).tolist() == [1.0, 0.0, 0.0]
    env.terminate_on_contact = False  # the base_contact termination off: a contact is no failure either
    assert A(rewards.failure_termination(env)).tolist() == [0.0, 0.0, 0.0]
    assert A(rewards.base_contact(env)).tolist() == [1.0, 0.0, 0.0]


@OPS
def test_action_rate_and_limits(torch_ops):
    a = np.stack([[0.5] * 10, [0.0] * 10])
    raw = np.stack([[1.5] + [0.0] * 9, [-2.0] * 2 + [0.9] * 8])
    env = Rows(torch_ops, buffers={"act": a, "prev": np.zeros((2, 10)), "raw": raw})
    np.testing.assert_allclose(A(rewards.action_rate(env, slice(0, 4))), [4 * 0.25, 0.0])
    np.testing.assert_allclose(A(rewards.action_rate(env, slice(4, 10))), [6 * 0.25, 0.0])
    np.testing.assert_allclose(A(rewards.action_limits(env)), [0.5, 2.0])


@OPS
def test_terminations(torch_ops):
    env = Rows(torch_ops, contact_row=[True, False], rows={"tilt": [36.0, 34.0]}, max_episode_length=10)
    env.episode_length_row = Rows(torch_ops, rows={"n": [10, 9]}).rows["n"]
    assert A(terminations.base_object_contact(env)).tolist() == [1.0, 0.0]
    assert A(terminations.object_tipped(env, 35.0)).tolist() == [1.0, 0.0]
    assert A(terminations.time_out(env)).tolist() == [1.0, 0.0]


def test_outcome_precedence():
    from cgx.sim.tasks import OUTCOMES

    assert OUTCOMES[outcomes.SUCCESS] == "success" and OUTCOMES[outcomes.TIMEOUT] == "timeout"
    final = T(0.1, 0.1, 0.5, 0.5, 0.5, 0.5, 0.5)
    coll = torch.tensor([True, False, True, False, False, False, True])
    tip = torch.tensor([True, True, True, True, False, False, False])
    disp = T(0.0, 1.0, 0.0, 1.0, 0.1, 1.0, 0.0)
    got = [OUTCOMES[i] for i in outcomes.classify(final, coll, tip, disp).tolist()]
    # collision > tipover > success: a tipped or bumped object inside the goal radius is a failure
    assert got == ["collision", "tipover", "collision", "tipover", "missed_contact", "timeout", "collision"]
    near = T(0.1, 0.1)
    assert [OUTCOMES[i] for i in outcomes.classify(near, torch.tensor([False, False]), torch.tensor([False, False]),
                                                   T(0.0, 1.0)).tolist()] == ["success", "success"]


def test_goals_uniform_in_disk():
    u = np.random.default_rng(0).random((2, 20000))
    r, a = events.goal_in_disk(u[0], u[1], 2.0)
    assert r.max() <= 2.0 and a.min() >= 0 and a.max() < 2 * math.pi
    # uniform by area: P(r < 1) = 1/4
    assert abs((r < 1.0).mean() - 0.25) < 0.02


def test_robot_near_object_clearance_and_heading():
    u = np.random.default_rng(1).random((3, 500))
    dist, bear, yaw = events.robot_near_object(*u, np.full(500, 1.2), spread=0.4, yaw_noise=0.5)
    assert dist.min() >= 1.2 and dist.max() <= 1.6
    x, y = dist * np.cos(bear), dist * np.sin(bear)
    to_obj = np.arctan2(-y, -x)
    off = np.abs(np.arctan2(np.sin(yaw - to_obj), np.cos(yaw - to_obj)))
    assert off.max() <= 0.5 + 1e-9
    assert np.array_equal(events.choose(np.array([0.0, 0.999, 0.5]), np.array([25, 25, 5])), [0, 24, 2])


def test_scale_actions_zero_is_stand_and_ones_are_limits():
    p = R.DEFAULT_PARAMS
    assert p.arm_action_scale == 1.0
    zero = R.scale_actions(torch.zeros(1, 10), torch.zeros(1), p)[0]
    assert zero[3].item() == pytest.approx(p.nominal_height)
    assert torch.allclose(zero[4:], torch.tensor(p.default_arm, dtype=torch.float64))
    hi = R.scale_actions(torch.ones(1, 10) * 5.0, torch.zeros(1), p)[0]  # clipped to 1
    lo = R.scale_actions(-torch.ones(1, 10), torch.zeros(1), p)[0]
    assert hi[:3].tolist() == pytest.approx([p.vx_max, p.vy_max, p.wz_max])
    assert hi[3].item() == pytest.approx(p.height_range[1]) and lo[3].item() == pytest.approx(p.height_range[0])
    # arm: default +- 1 rad, capped at the joint limits (hand-computed from the default pose and ranges)
    q0 = torch.tensor(p.default_arm, dtype=torch.float64)
    rng = torch.tensor(p.joint_ranges, dtype=torch.float64)
    assert torch.allclose(hi[4:], torch.tensor([1.0, 1.0, 2.4, 1.0, 0.55, 1.0], dtype=torch.float64))
    assert torch.allclose(lo[4:], torch.tensor([-1.0, -1.0, 0.4, -1.0, -1.45, -1.0], dtype=torch.float64))
    assert (hi[4:] <= rng[:, 1]).all() and (lo[4:] >= rng[:, 0]).all() and torch.allclose(hi[4:] - q0, q0 - lo[4:])
    # without a scale, a = +-1 are the joint limits
    full = R.RobotParams(arm_action_scale=None)
    assert torch.allclose(R.scale_actions(torch.ones(1, 10), torch.zeros(1), full)[0, 4:], rng[:, 1])
    assert torch.allclose(R.scale_actions(-torch.ones(1, 10), torch.zeros(1), full)[0, 4:], rng[:, 0])
    # body-frame command rotated by yaw: forward at yaw = 90 deg drives world +y
    fwd = R.scale_actions(torch.tensor([[1.0] + [0.0] * 9]), torch.tensor([math.pi / 2]), p)[0]
    assert fwd[0].item() == pytest.approx(0.0, abs=1e-6) and fwd[1].item() == pytest.approx(p.vx_max)
    # the scripted-controller inverses
    assert R.height_to_action(0.40, p) == pytest.approx(-0.75)
    q = torch.tensor([p.default_arm]) + 0.2
    a = torch.tensor(R.arm_to_action(q[0].numpy(), p))[None]
    assert torch.allclose(R.scale_actions(torch.cat([torch.zeros(1, 4), a], 1), torch.zeros(1), p)[0, 4:], q[0].double())


def test_numpy_action_scaling_matches_torch():
    g = torch.Generator().manual_seed(0)
    a = torch.rand(50, 10, generator=g, dtype=torch.float64) * 3 - 1.5
    yaw = torch.rand(50, generator=g, dtype=torch.float64) * 6 - 3
    want = R.scale_actions(a, yaw)
    consts = tuple(c.numpy() for c in R.scale_constants())
    got = R.scale_actions_np(a.numpy(), np.cos(yaw.numpy()), np.sin(yaw.numpy()), consts)
    assert np.allclose(got, want.numpy(), atol=1e-12)


def _mat(quat):
    import mujoco

    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, quat)
    return m.reshape(3, 3)


def _orientation_env(q, qq=None):
    n = q.shape[1]
    return SimpleNamespace(rows={"quat": q, "qq": qq}, yaw_cs_rows=(np.ones(n), np.zeros(n)))


def test_torch_and_numpy_rows_kinematics_agree():
    from cgx.sim import kinematics as K

    g = torch.Generator().manual_seed(3)
    q = torch.nn.functional.normalize(torch.randn(40, 4, generator=g, dtype=torch.float64), dim=1)
    v = torch.randn(40, 3, generator=g, dtype=torch.float64)
    rot = torch.from_numpy(np.stack([_mat(x) for x in q.numpy()]))
    ref = (rot @ v[:, :, None])[:, :, 0]
    assert torch.allclose(K.quat_rotate(q, v), ref, atol=1e-12)
    assert np.allclose(K.quat_rotate_rows(q.numpy().T, v.numpy().T).T, ref.numpy(), atol=1e-12)
    axes = np.array(observations.object_orientation(_orientation_env(q.numpy().T)))  # yaw 0: world = base
    assert np.allclose(axes[:3].T, rot[:, :, 0].numpy()) and np.allclose(axes[3:].T, rot[:, :, 1].numpy())
    tilt = torch.rad2deg(torch.arccos(rot[:, 2, 2].clamp(-1, 1)))
    assert np.allclose(K.tilt_deg_rows(q.numpy().T), tilt.numpy(), atol=1e-6)
    k = torch.nn.functional.normalize(torch.randn(40, 3, generator=g, dtype=torch.float64), dim=1)
    ang = torch.rand(40, generator=g, dtype=torch.float64) * 3
    qa = torch.cat([torch.cos(ang / 2)[:, None], k * torch.sin(ang / 2)[:, None]], 1)  # same rotation as a quaternion
    assert np.allclose(K.rotate_about_rows(k.numpy().T, ang.numpy(), v.numpy().T).T, K.quat_rotate(qa, v).numpy(), atol=1e-12)
    assert torch.allclose(K.rotate_about(k, ang, v), K.quat_rotate(qa, v), atol=1e-12)


def test_a_terminal_on_the_last_step_is_not_truncated():
    import numpy as np

    from cgx.sim.mdp import terminations

    time_out = np.array([True, True, False, False])
    terminated = np.array([False, True, True, False])
    failed = np.array([False, False, False, True])
    # time limit only -> bootstrap; time limit + collision -> terminal; collision -> terminal; NaN -> bootstrap
    assert terminations.truncated(time_out, terminated, failed).tolist() == [True, False, False, True]
