"""Batched rigid-body maths: quaternions, rotations, the arm's forward kinematics.

Why compute kinematics here rather than read MuJoCo sensors: ``mujoco.rollout`` records sensor data
computed at the start of each physics step (one substep behind the returned state), and a reset env
has no sensor data at all until it is stepped. Forward kinematics of the robot's serial chain from the
state itself is exact for both, and cheap when batched over all envs.

Numpy functions in "rows" layout (each component one contiguous row: the env's per-step path),
and two torch functions on (N, 3) tensors that the dishwasher's door geometry uses at construction.
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch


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


# ---------------------------------------------------------------------------------------------
# numpy, "rows" layout: a batch of vectors is a (3, N) array (quaternions (4, N)), so every
# component is one contiguous row. The env's per-step kinematics use these: a numpy op on 256
# floats costs ~0.4 us against ~1-2.5 us for torch, and the step makes ~150 of them.
# ---------------------------------------------------------------------------------------------


_YZX, _ZXY = [1, 2, 0], [2, 0, 1]


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for (3, ...) arrays (broadcast over the trailing dims): row i = a_j b_k - a_k b_j,
    all three rows in one multiply-multiply-subtract on cyclically permuted copies."""
    return a[_YZX] * b[_ZXY] - a[_ZXY] * b[_YZX]


def norm_rows(v: np.ndarray) -> np.ndarray:
    """Euclidean norm of each column of (k, N) rows: torch's ``Tensor.norm(dim=1)`` on the (N, k)
    copy, which is what the reference term functions run.

    Why torch and not numpy's ``vecdot``: the two round alike only where torch's CPU kernel sums the
    squares in numpy's order. On an AVX2 CPU torch's vectorised kernel differs by 1
    ulp in about one row in seven, so the fast path would no longer equal the term functions. The
    torch call costs about 17 us for 512 envs against 9 us, a few calls a step of about 75 ms."""
    return torch.from_numpy(np.ascontiguousarray(v.T)).norm(dim=1).numpy()


def quat_rotate_rows(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate v (3, N) by unit quaternions q (4, N) (w, x, y, z).

    Broadcasts: q (4, 1, N) rotates k vectors per env at once, v (3, k, N) (same values as k calls)."""
    u = q[1:]
    t = 2.0 * cross_rows(u, v)
    return v + q[0] * t + cross_rows(u, t)


def tilt_deg_rows(q: np.ndarray, qq: np.ndarray | None = None) -> np.ndarray:
    """Angle (deg) between the body z axis and world z, from quaternions (4, N) (``qq``: q * q if known)."""
    qq = q * q if qq is None else qq
    n = qq.sum(axis=0)
    zz = 1.0 - 2.0 * (qq[1] + qq[2]) / np.maximum(n, 1e-12)
    return np.degrees(np.arccos(np.minimum(np.maximum(zz, -1.0), 1.0)))


def rotate_about_rows(k: np.ndarray, angle: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rodrigues: rotate v (3, N) about unit axes k (3, N) by angles (N,)."""
    return rotate_about_parts_rows(k, np.cos(angle), np.sin(angle), v, *rodrigues_parts_rows(k, v))


def rodrigues_parts_rows(k: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(k x v, k . v): the angle-free parts of rotating v about k (precompute them for fixed k, v)."""
    return cross_rows(k, v), (k * v).sum(axis=0)


def rotate_about_parts_rows(k: np.ndarray, c: np.ndarray, s: np.ndarray, v: np.ndarray, kxv: np.ndarray,
                            kv: np.ndarray) -> np.ndarray:
    """:func:`rotate_about_rows` from cos/sin of the angle and :func:`rodrigues_parts_rows` (same values)."""
    return v * c + kxv * s + k * (kv * (1 - c))


def quat_mul_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


_QM_PERM = [[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]]
_QM_SIGN = np.array([[1.0, 1.0, 1.0, 1.0], [-1.0, 1.0, -1.0, 1.0], [-1.0, 1.0, 1.0, -1.0], [-1.0, -1.0, 1.0, 1.0]])


def quat_mul_terms(b: np.ndarray) -> np.ndarray:
    """(4, 4, N) ``t`` with a * b = ((a0 t[0] + a1 t[1]) + a2 t[2]) + a3 t[3] for quaternion rows a:
    precompute it for a fixed right factor b (4, N). Each output is the same sum, in the same
    order, of the same products as :func:`quat_mul_rows` (a minus is a plus of a negated product)."""
    return np.stack([_QM_SIGN[k][:, None] * b[_QM_PERM[k]] for k in range(4)])


def quat_mul_const_rows(a0: np.ndarray, a123: np.ndarray, terms: np.ndarray) -> np.ndarray:
    """a * b for a = [a0; a123] (a0 (N,), a123 (3, N)) and ``terms = quat_mul_terms(b)``."""
    return ((a0 * terms[0] + a123[0] * terms[1]) + a123[1] * terms[2]) + a123[2] * terms[3]


def axis_angle_quat_rows(k: np.ndarray, angle: np.ndarray) -> np.ndarray:
    h = angle / 2
    return np.concatenate([np.cos(h)[None], k * np.sin(h)])


def arm_site_rows(fk: ArmFK, base: np.ndarray, yaw: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The hook site ``ee`` in world: base (3, N) x/y/z, yaw (N,), q (6, N) -> (3, N)."""
    return arm_site_yaw_rows(fk, base, yaw, q)[0]


_FLIP = np.array([[-1.0], [1.0]])  # (2, 1): [-a; b] from [a; b] rows, exactly


def arm_site_yaw_rows(fk: ArmFK, base: np.ndarray, yaw: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(site (3, N), cos yaw, sin yaw): :func:`arm_site_rows` and the base yaw's cos/sin, which the
    caller needs too.

    Why it looks unlike the chain written out one op per row: at N = 256 a numpy op costs about the same for 256 or
    512 numbers, so the chain runs on (2, N) pairs of rows -- each planar rotation's two outputs in
    one op -- and all its angles go through one np.cos and one np.sin call. Every output element is
    the expression of the one-op-per-row chain: the same products and
    sums in the same order, sign flips being exact, so the values are identical to it, not merely
    close (tests/sim/test_sim_fast_path.py).
    """
    n = yaw.shape[0]
    ang = np.empty((7, n))
    ang[0:3] = q[3:]  # joints 4, 5, 6
    ang[3] = q[1]  # a: shoulder pitch
    np.add(q[1], q[2], out=ang[4])  # b: shoulder + elbow pitch
    np.add(yaw, q[0], out=ang[5])  # psi: base yaw + shoulder yaw
    ang[6] = yaw
    cs = np.empty((2, 7, n))  # cs[:, j] = [cos; sin] of angle j
    np.cos(ang, out=cs[0])
    np.sin(ang, out=cs[1])
    sc = cs[::-1]  # [sin; cos]
    vx = fk.l5 + fk.sx
    # v = (vx, vy, vz) = (l5 + sx, -sz s6, sz c6); [vz; vy]:
    vzy = cs[:, 2] * np.array([[fk.sz], [-fk.sz]])
    vz, vy = vzy[0], vzy[1]
    # u = Ry(q5) v: [ux; uz] = [c5 vx + s5 vz; -s5 vx + c5 vz]
    u = cs[:, 1] * np.array([[vx], [-vx]]) + sc[:, 1] * vz
    wx = u[0] + fk.lf
    # w = Rx(q4) u: [wy; wz] = [c4 vy - s4 uz; s4 vy + c4 uz]
    w = cs[:, 0] * vy + (sc[:, 0] * _FLIP) * u[1]
    # planar (shoulder-yaw frame): [px; pz] = [cb wx + sb wz + l1 ca; -sb wx + cb wz - l1 sa]
    p = ((cs[:, 4] * -_FLIP) * wx + sc[:, 4] * w[1]) + cs[:, 3] * np.array([[fk.l1], [-fk.l1]])
    m = fk.mount
    out = np.empty((3, n))
    # [x; y] = base + [cy; sy] m0 + [-sy; cy] m1 + [cp; sp] px + [-sp; cp] wy
    out[0:2] = (((base[0:2] + cs[:, 6] * m[0]) + (sc[:, 6] * _FLIP) * m[1]) + cs[:, 5] * p[0]) + (sc[:, 5] * _FLIP) * w[0]
    out[2] = base[2] + (m[2] + fk.sh) + p[1]
    return out, cs[0, 6], cs[1, 6]
