"""Batched rigid-body maths in torch: quaternions, yaw frames, the arm's forward kinematics.

Why compute kinematics here rather than read MuJoCo sensors: ``mujoco.rollout`` records sensor data
computed at the start of each physics step (one substep behind the returned state), and a reset env
has no sensor data at all until it is stepped. Forward kinematics of the robot's serial chain from the
state itself is exact for both, and cheap when batched over all envs.

Two flavours: torch functions on (N, 3) tensors (the reference, used by the term functions and
tests) and numpy functions in "rows" layout (used by the env's per-step hot path).
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch


def quat_to_mat(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) unit quaternions (w, x, y, z) -> (..., 3, 3) rotation matrices."""
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    w, x, y, z = q.unbind(-1)
    r = torch.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        dim=-1,
    )
    return r.reshape(*q.shape[:-1], 3, 3)


def world_to_base(v: torch.Tensor, yaw: torch.Tensor, cs: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
    """Rotate world-frame vectors (N, 3) into the (yaw-only) base frame (``cs``: cached cos/sin of yaw)."""
    c, s = cs if cs is not None else (torch.cos(yaw), torch.sin(yaw))
    x, y = v[:, 0], v[:, 1]
    return torch.stack([c * x + s * y, -s * x + c * y, v[:, 2]], dim=1)


def tilt_deg(quat: torch.Tensor) -> torch.Tensor:
    """Angle (deg) between a body's z axis and world z, from its quaternion (N, 4)."""
    w, x, y, _ = quat.unbind(-1)
    n = (quat * quat).sum(-1).clamp_min(1e-12)
    zz = 1 - 2 * (x * x + y * y) / n
    return torch.rad2deg(torch.arccos(zz.clamp(-1.0, 1.0)))


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors v (N, 3) by unit quaternions q (N, 4) (w, x, y, z); elementwise, no bmm."""
    w, u = q[:, :1], q[:, 1:]
    t = 2.0 * torch.linalg.cross(u, v, dim=1)
    return v + w * t + torch.linalg.cross(u, t, dim=1)


def rotate_about(axis: torch.Tensor, angle: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rodrigues: rotate v (N, 3) about unit axes (N, 3) by angles (N,), elementwise."""
    c, s = torch.cos(angle)[:, None], torch.sin(angle)[:, None]
    kv = (axis * v).sum(dim=1, keepdim=True)
    return v * c + torch.linalg.cross(axis, v, dim=1) * s + axis * kv * (1 - c)


def quat_axes_xy(q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """First two columns (body x and y axes in world) of the rotation of quaternions q (N, 4)."""
    w, x, y, z = q.unbind(-1)
    c0 = torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], dim=1)
    c1 = torch.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], dim=1)
    return c0, c1


class ArmFK:
    """Closed-form forward kinematics of cgx's arm (robot.py's geometry) to the hook site ``ee``.

    Why closed form: batched 3x3 matrix products cost ~14 us each in torch at N = 256, while this is
    ~50 elementwise ops. The chain is yaw(base) * Rz(q1) * Ry(q2) * Ry(q3) * Rx(q4) * Ry(q5) * Rx(q6)
    with link offsets along x; tests check it against MuJoCo's own kinematics.
    """

    def __init__(self, model: mujoco.MjModel):
        bp = lambda name: model.body_pos[model.body(name).id]  # noqa: E731
        self.mount = [float(v) for v in bp("arm_link1")]
        self.sh = float(bp("arm_link2")[2])
        self.l1 = float(bp("arm_link3")[0])
        self.lf = float(bp("arm_link4")[0] + bp("arm_link5")[0])
        self.l5 = float(bp("ee")[0])
        sp = model.site_pos[model.site("ee").id]
        self.sx, self.sz = float(sp[0]), float(sp[2])
        if abs(sp[1]) > 1e-12:
            raise ValueError("ArmFK assumes the ee site in the arm's plane (y = 0)")

    def site_position(self, base_pos: torch.Tensor, yaw: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        qt = q.T.contiguous()  # rows are contiguous: cheaper elementwise ops below
        c, s = torch.cos(qt), torch.sin(qt)
        a = qt[1]
        b = qt[1] + qt[2]
        ca, sa, cb, sb = torch.cos(a), torch.sin(a), torch.cos(b), torch.sin(b)
        # v = (l5 + sx, -sz s6, sz c6) in the link-5 frame; u = Ry(q5) v; w = Rx(q4) u
        vx = self.l5 + self.sx
        vy = -self.sz * s[5]
        vz = self.sz * c[5]
        ux = c[4] * vx + s[4] * vz
        uz = -s[4] * vx + c[4] * vz
        wx = ux + self.lf
        wy = c[3] * vy - s[3] * uz
        wz = s[3] * vy + c[3] * uz
        # planar (shoulder-yaw frame): Ry(b) w + Ry(a) (l1, 0, 0)
        px = cb * wx + sb * wz + self.l1 * ca
        py = wy
        pz = -sb * wx + cb * wz - self.l1 * sa
        cy, sy = torch.cos(yaw), torch.sin(yaw)
        psi = yaw + qt[0]
        cp, spsi = torch.cos(psi), torch.sin(psi)
        m = self.mount
        x = base_pos[:, 0] + cy * m[0] - sy * m[1] + cp * px - spsi * py
        y = base_pos[:, 1] + sy * m[0] + cy * m[1] + spsi * px + cp * py
        z = base_pos[:, 2] + m[2] + self.sh + pz
        return torch.stack([x, y, z], dim=1)


# ---------------------------------------------------------------------------------------------
# numpy, "rows" layout: a batch of vectors is a (3, N) array (quaternions (4, N)), so every
# component is one contiguous row. The env's per-step kinematics use these: a numpy op on 256
# floats costs ~0.4 us against ~1-2.5 us for torch, and the step makes ~150 of them.
# ---------------------------------------------------------------------------------------------


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def quat_rotate_rows(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate v (3, N) by unit quaternions q (4, N) (w, x, y, z)."""
    u = q[1:]
    t = 2.0 * cross_rows(u, v)
    return v + q[0] * t + cross_rows(u, t)


def tilt_deg_rows(q: np.ndarray) -> np.ndarray:
    """Angle (deg) between the body z axis and world z, from quaternions (4, N)."""
    n = (q * q).sum(axis=0)
    zz = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]) / np.maximum(n, 1e-12)
    return np.degrees(np.arccos(np.clip(zz, -1.0, 1.0)))


def quat_axes_rows(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body x and y axes in world (each (3, N)) from quaternions (4, N)."""
    w, x, y, z = q
    c0 = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
    c1 = np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)])
    return c0, c1


def rotate_about_rows(k: np.ndarray, angle: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rodrigues: rotate v (3, N) about unit axes k (3, N) by angles (N,)."""
    c, s = np.cos(angle), np.sin(angle)
    return v * c + cross_rows(k, v) * s + k * ((k * v).sum(axis=0) * (1 - c))


def quat_mul_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def axis_angle_quat_rows(k: np.ndarray, angle: np.ndarray) -> np.ndarray:
    h = angle / 2
    return np.concatenate([np.cos(h)[None], k * np.sin(h)])


def arm_site_rows(fk: ArmFK, base: np.ndarray, yaw: np.ndarray, q: np.ndarray) -> np.ndarray:
    """:meth:`ArmFK.site_position` in numpy rows: base (3, N) x/y/z, yaw (N,), q (6, N) -> (3, N)."""
    c, s = np.cos(q), np.sin(q)
    a = q[1]
    b = q[1] + q[2]
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    vx = fk.l5 + fk.sx
    vy = -fk.sz * s[5]
    vz = fk.sz * c[5]
    ux = c[4] * vx + s[4] * vz
    uz = -s[4] * vx + c[4] * vz
    wx = ux + fk.lf
    wy = c[3] * vy - s[3] * uz
    wz = s[3] * vy + c[3] * uz
    px = cb * wx + sb * wz + fk.l1 * ca
    pz = -sb * wx + cb * wz - fk.l1 * sa
    cy, sy = np.cos(yaw), np.sin(yaw)
    psi = yaw + q[0]
    cp, sp = np.cos(psi), np.sin(psi)
    m = fk.mount
    return np.stack([base[0] + cy * m[0] - sy * m[1] + cp * px - sp * wy,
                     base[1] + sy * m[0] + cy * m[1] + sp * px + cp * wy,
                     base[2] + (m[2] + fk.sh) + pz])
