"""Observation terms: pure functions ``func(env) -> (N, d)`` tensors, all in the base (yaw) frame.

The policy group is what a legged robot with an object tracker could know; the critic group adds
privileged simulator state (object velocities, the sampled contact point, mass and friction), which
only the critic sees, as in the paper.
"""

from __future__ import annotations

import torch

from cgx.sim.kinematics import quat_axes_xy, world_to_base


def arm_joint_pos(env) -> torch.Tensor:
    return env.arm_q - env.arm_q_default


def arm_joint_vel(env) -> torch.Tensor:
    return env.arm_dq


def projected_gravity(env) -> torch.Tensor:
    """Gravity in the base frame; constant for the tracked base (no roll/pitch), kept for a legged backend."""
    g = torch.zeros(env.num_envs, 3, dtype=env.arm_q.dtype)
    g[:, 2] = -1.0
    return g


def base_velocity(env) -> torch.Tensor:
    """Base linear velocity (3) and yaw rate (1) in the base frame, and the base height (1)."""
    v = world_to_base(env.base_lin_vel, env.base_yaw, env.yaw_cs)
    return torch.cat([v, env.base_yaw_rate[:, None], env.base_pos[:, 2:3]], dim=1)


def last_action(env) -> torch.Tensor:
    return env.actions


def object_position(env) -> torch.Tensor:
    return world_to_base(env.obj_pos - env.base_pos, env.base_yaw, env.yaw_cs)


def object_orientation(env) -> torch.Tensor:
    """First two columns of the object's rotation in the base frame (continuous, unlike a quaternion)."""
    c0, c1 = quat_axes_xy(env.obj_quat)
    return torch.cat([world_to_base(c0, env.base_yaw, env.yaw_cs), world_to_base(c1, env.base_yaw, env.yaw_cs)], dim=1)


def goal_error(env) -> torch.Tensor:
    return world_to_base(env.goal_err, env.base_yaw, env.yaw_cs)


def object_velocity(env) -> torch.Tensor:
    """Privileged: object (tracked point) linear and angular velocity in the base frame."""
    return torch.cat([world_to_base(env.obj_vel, env.base_yaw, env.yaw_cs), world_to_base(env.obj_ang_vel, env.base_yaw, env.yaw_cs)], dim=1)


def contact_target(env) -> torch.Tensor:
    """Privileged: the sampled contact point relative to the base, in the base frame."""
    return world_to_base(env.target_pos - env.base_pos, env.base_yaw, env.yaw_cs)


def object_physics(env) -> torch.Tensor:
    """Privileged: object mass (kg) and friction coefficient."""
    return torch.stack([env.obj_mass, env.obj_friction], dim=1)


POLICY = (arm_joint_pos, arm_joint_vel, projected_gravity, base_velocity, last_action, object_position,
          object_orientation, goal_error)
CRITIC_EXTRA = (object_velocity, contact_target, object_physics)
