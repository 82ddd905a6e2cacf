"""The mobile manipulator, built with ``mujoco.MjSpec``: a velocity-tracking base, a 6-DoF arm, a hook.

Why a tracker and not legs: the paper's legged base follows a 4-D command (vx, vy, wz, base height)
through a frozen locomotion policy. What the manipulation policy sees of that is a base that tracks
its command with a lag and bounded accelerations. cgx models exactly that, so a legged backend can
later replace it behind the same 10-D action interface (4 base commands + 6 arm joint targets):

- base: one body on slide-x, slide-y, hinge-yaw and slide-z joints (qpos[0:4] = x, y, yaw, height).
  x/y/yaw are driven by velocity actuators whose command passes a first-order filter
  (``dyntype=filter``, time constant ``command_lag``) -- the tracked legged base's command lag -- and
  whose force/torque is bounded (``forcerange``), which bounds the base's accelerations. The height is
  a position actuator through the same filter. Gravity is compensated (``gravcomp=1``) as a legged
  robot's stance controller would. The body-frame (vx, vy) command is rotated by the base yaw into the
  world-frame x/y actuators once per control step (yaw moves at most 0.02 rad in one step).
- base collision geometry: the torso plus four leg capsules. They do not collide with the floor (the
  tracker carries the base), only with the object, and a base-object contact sensor ends the episode
  (``collision``): only the arm and the hook may touch the object.
- arm: 6 revolute joints (shoulder yaw, shoulder pitch, elbow pitch, forearm roll, wrist pitch,
  wrist roll), position actuators, real joint limits (the shoulder-pitch limit is what makes the base
  height command matter for low targets), about 0.97 m reach from the shoulder, mounted on the front
  top of the base.
- hook: a J-shaped end-effector (shaft, finger, back-pointing tip) whose inner opening (~6.5 cm)
  catches a 3-6 cm chair leg when the wrist is rolled so the J lies horizontally. Site ``ee`` sits in
  the middle of the J; the rewards and the hook-height penalty use it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import torch

BASE_JOINTS = ("base_x", "base_y", "base_yaw", "base_z")
ARM_JOINTS = ("arm_j1", "arm_j2", "arm_j3", "arm_j4", "arm_j5", "arm_j6")
ARM_BODIES = ("arm_link1", "arm_link2", "arm_link3", "arm_link4", "arm_link5", "ee")
NUM_ACTIONS = 10

# Collision bits. Floor and objects use the MJCF default (contype=1, conaffinity=1). The scene adds
# bit 2 to the object's conaffinity, so base geoms (contype=2, conaffinity=2) touch the object but
# neither the floor nor the arm.
BASE_CONTYPE = 2


@dataclass(frozen=True)
class RobotParams:
    """Robot numbers (choices, not paper facts; see docs/design.md, "Simulation")."""

    base_mass: float = 50.0
    base_half_size: tuple[float, float, float] = (0.40, 0.22, 0.10)
    leg_length: float = 0.28
    nominal_height: float = 0.55
    height_range: tuple[float, float] = (0.35, 0.60)
    vx_max: float = 1.0
    vy_max: float = 0.5
    wz_max: float = 1.0
    command_lag: float = 0.1  # s, first-order filter on every base command
    # Velocity-loop gains and force bounds. Bounds over mass give the acceleration limits:
    # 200 N / ~58 kg ~ 3.4 m/s^2 linear, 40 Nm / ~5 kg m^2 ~ 8 rad/s^2 yaw.
    kv_lin: float = 2000.0
    force_lin: float = 200.0
    kv_yaw: float = 200.0
    torque_yaw: float = 40.0
    kp_height: float = 20000.0
    kv_height: float = 2000.0
    force_height: float = 1500.0
    # Arm: link lengths (m), masses (kg), joint limits (rad), torque limits (Nm), default pose.
    mount: tuple[float, float, float] = (0.30, 0.0, 0.10)
    shoulder_height: float = 0.08
    upper_arm: float = 0.45
    forearm: float = 0.40
    hook_shaft: float = 0.12
    hook_finger: float = 0.09
    hook_tip: float = 0.04
    link_masses: tuple[float, ...] = (1.5, 3.0, 2.0, 1.0, 0.8, 0.5)
    joint_ranges: tuple[tuple[float, float], ...] = (
        (-2.6, 2.6),  # shoulder yaw
        (-1.2, 1.2),  # shoulder pitch (+ = down); the real limit that makes base height matter
        (-0.3, 2.6),  # elbow pitch (+ = bend down)
        (-2.8, 2.8),  # forearm roll
        (-1.8, 1.8),  # wrist pitch
        (-2.8, 2.8),  # wrist roll
    )
    torque_limits: tuple[float, ...] = (120.0, 150.0, 100.0, 40.0, 40.0, 30.0)
    kp_arm: tuple[float, ...] = (400.0, 600.0, 400.0, 100.0, 100.0, 60.0)
    # Hook ~0.85 m ahead and 0.20 m high at the nominal base height: a push-ready pose. A box of width w
    # pushed at height h tips before it slides when h > w / (2 mu); the old pose (hook 0.40 m high)
    # tipped 12 of 128 boxes in a straight scripted push, this one 1 (reports/tuning.md).
    default_arm: tuple[float, ...] = (0.0, 0.0, 1.4, 0.0, -0.45, 0.0)
    # Arm action scale: a = +-1 is default +- this many rad (capped at the joint limits), as Isaac Lab's
    # joint-position actions scale around the default pose. None: a = +-1 are the joint limits. Why:
    # mapped to the full range, an action std of 0.3 swung the shoulder by ~0.8 rad from one 50 Hz step
    # to the next and the flailing arm knocked boxes over (reports/tuning.md).
    arm_action_scale: float | None = 1.0
    arm_damping: float = 2.0
    extra: dict = field(default_factory=dict)


DEFAULT_PARAMS = RobotParams()


def _capsule(body, name, p0, p1, radius, mass=None, contype=1, conaffinity=1, rgba=(0.6, 0.6, 0.65, 1)):
    g = body.add_geom()
    g.name = name
    g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    g.fromto = np.array([*p0, *p1], dtype=float)
    g.size = np.array([radius, 0, 0], dtype=float)
    g.contype, g.conaffinity = contype, conaffinity
    g.rgba = np.array(rgba, dtype=float)
    if mass is not None:
        g.mass = mass
    return g


def add_robot(spec: mujoco.MjSpec, p: RobotParams = DEFAULT_PARAMS) -> None:
    """Add the robot (bodies, joints, actuators) to ``spec``'s worldbody.

    Joint order in qpos/qvel is the order added here: 4 base joints, then 6 arm joints; the object's
    joints come first only if the object spec declared them earlier -- the scene therefore adds the
    robot BEFORE attaching/merging object joints (see cgx.sim.scene).
    """
    base = spec.worldbody.add_body()
    base.name = "base"
    base.gravcomp = 1.0
    for name, jtype, axis in (
        ("base_x", mujoco.mjtJoint.mjJNT_SLIDE, (1, 0, 0)),
        ("base_y", mujoco.mjtJoint.mjJNT_SLIDE, (0, 1, 0)),
        ("base_yaw", mujoco.mjtJoint.mjJNT_HINGE, (0, 0, 1)),
        ("base_z", mujoco.mjtJoint.mjJNT_SLIDE, (0, 0, 1)),
    ):
        j = base.add_joint()
        j.name, j.type, j.axis = name, jtype, np.array(axis, dtype=float)
        j.armature = 0.0
    hx, hy, hz = p.base_half_size
    torso = base.add_geom()
    torso.name = "base_torso"
    torso.type = mujoco.mjtGeom.mjGEOM_BOX
    torso.size = np.array([hx, hy, hz])
    torso.mass = p.base_mass
    torso.contype, torso.conaffinity = BASE_CONTYPE, BASE_CONTYPE
    torso.rgba = np.array([0.25, 0.3, 0.4, 1.0])
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        x, y = sx * (hx - 0.08), sy * (hy - 0.02)
        _capsule(base, f"base_leg{i}", (x, y, -hz), (x, y, -hz - p.leg_length), 0.04, mass=0.0,
                 contype=BASE_CONTYPE, conaffinity=BASE_CONTYPE, rgba=(0.2, 0.22, 0.3, 1))
    s = base.add_site()
    s.name = "base_site"

    # Arm. Link frames: x along the link, joints at the body origin.
    axes = ((0, 0, 1), (0, 1, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0))
    offsets = (
        p.mount,
        (0.0, 0.0, p.shoulder_height),
        (p.upper_arm, 0.0, 0.0),
        (0.12, 0.0, 0.0),
        (p.forearm - 0.12, 0.0, 0.0),
        (0.05, 0.0, 0.0),
    )
    parent = base
    for k in range(6):
        b = parent.add_body()
        b.name = ARM_BODIES[k]
        b.pos = np.array(offsets[k], dtype=float)
        b.gravcomp = 1.0
        j = b.add_joint()
        j.name = ARM_JOINTS[k]
        j.type = mujoco.mjtJoint.mjJNT_HINGE
        j.axis = np.array(axes[k], dtype=float)
        j.range = np.array(p.joint_ranges[k], dtype=float)
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.damping = np.array([p.arm_damping, 0.0, 0.0])
        j.armature = 0.01
        m = p.link_masses[k]
        if k == 0:
            _capsule(b, "arm_g1", (0, 0, 0), (0, 0, p.shoulder_height), 0.055, mass=m)
        elif k == 1:
            _capsule(b, "arm_g2", (0.03, 0, 0), (p.upper_arm - 0.03, 0, 0), 0.045, mass=m)
        elif k == 2:
            _capsule(b, "arm_g3", (0.03, 0, 0), (0.12, 0, 0), 0.04, mass=m)
        elif k == 3:
            _capsule(b, "arm_g4", (0.0, 0, 0), (p.forearm - 0.12 - 0.03, 0, 0), 0.035, mass=m)
        elif k == 4:
            _capsule(b, "arm_g5", (0.0, 0, 0), (0.05, 0, 0), 0.03, mass=m)
        else:  # the hook
            L, F, T = p.hook_shaft, p.hook_finger, p.hook_tip
            _capsule(b, "hook_shaft", (0, 0, 0), (L, 0, 0), 0.015, mass=m * 0.6, rgba=(0.85, 0.5, 0.1, 1))
            _capsule(b, "hook_finger", (L, 0, 0), (L, 0, -F), 0.012, mass=m * 0.3, rgba=(0.85, 0.5, 0.1, 1))
            _capsule(b, "hook_tip", (L, 0, -F), (L - T, 0, -F), 0.010, mass=m * 0.1, rgba=(0.85, 0.5, 0.1, 1))
            es = b.add_site()
            es.name = "ee"
            es.pos = np.array([L - 0.03, 0.0, -F / 2])
            es.size = np.array([0.01, 0, 0])
        parent = b

    # Base actuators: filtered velocity commands (x, y, yaw) and a filtered height position command.
    def filtered(name, joint, kv, kp, frc):
        a = spec.add_actuator()
        a.name = name
        a.target = joint
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
        a.dynprm = np.array([p.command_lag] + [0.0] * 9)
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        if kp > 0:  # position: kp * (act - q) - kv * qdot
            a.gainprm = np.array([kp] + [0.0] * 9)
            a.biasprm = np.array([0.0, -kp, -kv] + [0.0] * 7)
        else:  # velocity: kv * (act - qdot)
            a.gainprm = np.array([kv] + [0.0] * 9)
            a.biasprm = np.array([0.0, 0.0, -kv] + [0.0] * 7)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = np.array([-frc, frc])
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        return a

    filtered("base_vx", "base_x", p.kv_lin, 0.0, p.force_lin)
    filtered("base_vy", "base_y", p.kv_lin, 0.0, p.force_lin)
    filtered("base_wz", "base_yaw", p.kv_yaw, 0.0, p.torque_yaw)
    filtered("base_h", "base_z", p.kv_height, p.kp_height, p.force_height)
    for k in range(6):
        a = spec.add_actuator()
        a.name = f"act_{ARM_JOINTS[k]}"
        a.target = ARM_JOINTS[k]
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=p.kp_arm[k], dampratio=1.0)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = np.array([-p.torque_limits[k], p.torque_limits[k]])
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.ctrlrange = np.array(p.joint_ranges[k], dtype=float)


def scale_constants(p: RobotParams = DEFAULT_PARAMS):
    """(offset, scale_up, scale_down) per action dimension: ctrl = offset + a * (up if a >= 0 else down).

    Cache them: building tensors costs more than using them.
    """
    rng = torch.tensor(p.joint_ranges, dtype=torch.float64)
    q0 = torch.tensor(p.default_arm, dtype=torch.float64)
    lo, hi = p.height_range
    h0 = p.nominal_height
    arm_up, arm_down = rng[:, 1] - q0, q0 - rng[:, 0]
    if p.arm_action_scale is not None:
        arm_up, arm_down = arm_up.clamp(max=p.arm_action_scale), arm_down.clamp(max=p.arm_action_scale)
    off = torch.cat([torch.tensor([0.0, 0.0, 0.0, h0], dtype=torch.float64), q0])
    up = torch.cat([torch.tensor([p.vx_max, p.vy_max, p.wz_max, hi - h0], dtype=torch.float64), arm_up])
    down = torch.cat([torch.tensor([p.vx_max, p.vy_max, p.wz_max, h0 - lo], dtype=torch.float64), arm_down])
    return off, up, down


def scale_actions(actions, yaw, p: RobotParams = DEFAULT_PARAMS, consts=None, cs=None):
    """10-D actions in [-1, 1] -> the 10 actuator controls (torch, batched, float64).

    Base (vx, vy, wz) scale linearly by the command ranges; (vx, vy) is rotated from the body frame to
    the world frame by the base yaw. The height and the arm targets map piecewise-linearly so that
    a = 0 is the nominal height / default arm pose and a = +-1 are the height limits and default +-
    ``arm_action_scale`` rad, capped at the joint limits (zero action = stand).
    """
    off, up, down = consts if consts is not None else scale_constants(p)
    a = actions.to(torch.float64).clamp(-1.0, 1.0)
    ctrl = off + a * torch.where(a >= 0, up, down)
    c, s = cs if cs is not None else (torch.cos(yaw), torch.sin(yaw))
    vx, vy = ctrl[:, 0].clone(), ctrl[:, 1].clone()
    ctrl[:, 0] = c * vx - s * vy
    ctrl[:, 1] = s * vx + c * vy
    return ctrl


def reach(p: RobotParams = DEFAULT_PARAMS) -> float:
    """Distance from the shoulder pitch axis to the hook's far end with the arm straight."""
    return p.upper_arm + p.forearm + 0.05 + p.hook_shaft


def default_arm(p: RobotParams = DEFAULT_PARAMS) -> np.ndarray:
    return np.asarray(p.default_arm, dtype=float)


def height_to_action(h: float, p: RobotParams = DEFAULT_PARAMS) -> float:
    """Inverse of the height scaling (scripted controllers, tests)."""
    lo, hi = p.height_range
    h0 = p.nominal_height
    return (h - h0) / (hi - h0) if h >= h0 else (h - h0) / (h0 - lo)


def arm_to_action(q, p: RobotParams = DEFAULT_PARAMS) -> np.ndarray:
    """Inverse of the arm target scaling (scripted controllers, tests)."""
    q = np.asarray(q, dtype=float)
    _, up, down = (c.numpy() for c in scale_constants(p))
    q0 = np.asarray(p.default_arm)
    return np.where(q >= q0, (q - q0) / up[4:], (q - q0) / down[4:])


__all__ = [
    "ARM_BODIES", "ARM_JOINTS", "BASE_JOINTS", "DEFAULT_PARAMS", "NUM_ACTIONS", "RobotParams",
    "add_robot", "scale_actions", "reach", "height_to_action", "arm_to_action",
]


def scale_actions_np(actions: np.ndarray, cos_yaw: np.ndarray, sin_yaw: np.ndarray, consts, clip: bool = True) -> np.ndarray:
    """:func:`scale_actions` in numpy (the env's hot path; ``consts`` from :func:`scale_constants`).

    ``clip=False``: the caller has clipped ``actions`` to [-1, 1] already."""
    off, up, down = consts if isinstance(consts[0], np.ndarray) else (np.asarray(c) for c in consts)
    a = np.minimum(np.maximum(actions, -1.0), 1.0) if clip else actions  # = np.clip, without its wrapper
    ctrl = off + a * np.where(a >= 0, up, down)
    vx, vy = ctrl[:, 0].copy(), ctrl[:, 1].copy()
    ctrl[:, 0] = cos_yaw * vx - sin_yaw * vy
    ctrl[:, 1] = sin_yaw * vx + cos_yaw * vy
    return ctrl
