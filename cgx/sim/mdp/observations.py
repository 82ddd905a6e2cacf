"""Observation terms: ``func(env) -> (d, N)`` rows, all in the base (yaw) frame, each written once
(numpy rows on the CPU env, torch tensors on a device; see cgx.sim.mdp.rewards for what a term
reads; ``env.yaw_cs_rows`` is the base yaw's (cos, sin), (N,) each).

The policy group is what a legged robot with an object tracker could know; the critic group adds
privileged simulator state (object velocities, the sampled contact point, mass and friction), which
only the critic sees, as in the paper. The observation manager (cgx.sim.managers.observe) writes
a group's terms, in order, into one (d, N) buffer.
"""

from __future__ import annotations


def to_base(env, v) -> list:
    """World-frame vectors (3, N) -> base-frame rows [x, y, z]: the yaw rotation only."""
    c, s = env.yaw_cs_rows
    return [c * v[0] + s * v[1], c * v[1] - s * v[0], v[2]]


def arm_joint_pos(env):
    return env.rows["q"] - env.arm_q_default_col


def arm_joint_vel(env):
    return env.rows["dq"]


def projected_gravity(env):
    """Gravity in the base frame, (3, 1): constant for the tracked base (no roll/pitch), kept for a
    legged backend (the manager broadcasts it over the envs)."""
    return env.gravity_col


def base_velocity(env):
    """Base linear velocity (3) and yaw rate (1) in the base frame, and the base height (1)."""
    r = env.rows
    return to_base(env, r["blv"]) + [r["yaw_rate"], r["base"][2]]


def last_action(env):
    return env.buffers["act"].T


def object_position(env):
    r = env.rows
    return to_base(env, r["pos"] - r["base"])


def object_orientation(env):
    """First two columns of the object's rotation in the base frame (continuous, unlike a quaternion)."""
    r = env.rows
    w, x, y, z = r["quat"]
    qq = r.get("qq")
    xx, yy, zz = (x * x, y * y, z * z) if qq is None else (qq[1], qq[2], qq[3])
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    c0 = [1 - 2 * (yy + zz), 2 * (xy + wz), 2 * (xz - wy)]
    c1 = [2 * (xy - wz), 1 - 2 * (xx + zz), 2 * (yz + wx)]
    return to_base(env, c0) + to_base(env, c1)


def goal_error(env):
    return to_base(env, env.rows["err"])


def object_velocity(env):
    """Privileged: object (tracked point) linear and angular velocity in the base frame."""
    r = env.rows
    return to_base(env, r["vel"]) + to_base(env, r["ang"])


def contact_target(env):
    """Privileged: the sampled contact point relative to the base, in the base frame."""
    r = env.rows
    return to_base(env, r["target"] - r["base"])


def object_physics(env):
    """Privileged: object mass (kg) and friction coefficient."""
    return [env.buffers["obj_mass"], env.buffers["obj_friction"]]


POLICY = (arm_joint_pos, arm_joint_vel, projected_gravity, base_velocity, last_action, object_position,
          object_orientation, goal_error)
CRITIC_EXTRA = (object_velocity, contact_target, object_physics)
