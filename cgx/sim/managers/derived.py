"""Derived state: what the terms read, computed once a step from the physics state.

Why numpy "rows": every state component is one contiguous row of N values (the state buffer
transposed), so each quantity is a few numpy ops on rows (cgx.sim.kinematics ``*_rows``). At
N = 256 a numpy op costs ~0.4 us, a torch op ~1-2.5 us, a torch advanced index ~8 us and a batched
3x3 matmul ~14 us. The env's torch (N, 3) attributes (``obj_pos``, ``goal_err``, ``ee_pos``, ...)
are built from these rows on first access in a step. Also here: the dishwasher door's fixed
geometry, from which its handle and contact target are swung each step.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import torch

from cgx.sim import scene as S
from cgx.sim.kinematics import (ArmFK, arm_site_yaw_rows, cross_rows, norm_rows, quat_mul_const_rows, quat_mul_terms,
                                quat_rotate, quat_rotate_rows, rodrigues_parts_rows, rotate_about_parts_rows,
                                tilt_deg_rows)


def update(env, st: np.ndarray | None = None, with_ee: bool = True) -> None:
    """Kinematic quantities every term reads, from the state buffer (``st``: it in rows layout).

    Computed in numpy "rows" layout (cgx.sim.kinematics ``*_rows``: every component one
    contiguous row) into ``env._rows``: at N = 256 a numpy op costs ~0.4 us, a torch op
    ~1-2.5 us, a torch advanced index ~8 us and a batched 3x3 matmul ~14 us. The torch (N, 3)
    attributes the term functions read (``obj_pos``, ``goal_err``, ``ee_pos``, ...) are built
    from these rows on first access in a step (see ``_derived``), so the hot path never
    pays for them.
    """
    st = np.ascontiguousarray(env.state.T) if st is None else st
    env._cache = {}
    rows, env._yaw_cs_np = env._derive(st, None, with_ee)
    env._rows = _Rows(env.fk, **rows)


def update_at(env, idn: np.ndarray) -> None:
    """:meth:`_update_derived` for the envs ``idn`` only (after their reset): the other envs'
    state has not changed since this step's full pass, so only these columns are recomputed and
    written into the rows. Every derived value is elementwise in the env (the same expression per
    column, whatever the other columns hold), so the rows are the full pass's values (the
    sim tests and the 300-step dumps compare them). The hook site is dropped: it is recomputed
    for all envs if someone asks before the next step (as after a full reset)."""
    env._cache = {}
    st = np.ascontiguousarray(env.state[idn].T)
    sub, (cy, sy) = env._derive(st, idn, with_ee=False)
    r = env._rows
    r.pop("ee", None)
    for key, v in sub.items():
        if v is not None:
            r[key][..., idn] = v
    env._yaw_cs_np[0][idn] = cy
    env._yaw_cs_np[1][idn] = sy


def derive(env, st: np.ndarray, idn: np.ndarray | None, with_ee: bool) -> tuple[dict, tuple]:
    """The derived rows of the state columns ``st`` (nstate, n): all envs (``idn`` None) or the
    envs ``idn`` (their per-env constants gathered); returns (rows, (cos yaw, sin yaw))."""
    sl = env._sl
    n = st.shape[1]
    at = (lambda a: a) if idn is None else (lambda a: a[..., idn])  # noqa: E731  per-env constants
    bq, bv = st[sl["base_q"]], st[sl["base_v"]]
    base_blv = st[env._base_rows]  # base x, y, z and vx, vy, vz in one gather
    base, blv = base_blv[:3], base_blv[3:]
    yaw = bq[2]
    q = st[sl["arm_q"]]
    if with_ee:
        ee, cy, sy = arm_site_yaw_rows(env.fk, base, yaw, q)
    else:  # after a reset only the observations are needed now; the hook when asked for (_Rows)
        ee, cy, sy = None, np.cos(yaw), np.sin(yaw)
    nb = env._np
    pts = at(nb["target_local"].T)
    goal = at(nb["goal"].T)
    qq = None
    if env.kind == "free":
        pos, quat = st[sl["obj_pos"]], st[sl["obj_quat"]]
        vel = st[sl["obj_linvel"]]
        v2 = np.empty((3, 2, n))  # angular velocity (body frame) and contact point (object frame)
        v2[:, 0] = st[sl["obj_angvel"]]
        v2[:, 1] = pts
        rot = quat_rotate_rows(quat[:, None], v2)  # both rotated to world in one pass
        ang = rot[:, 0]
        qq = quat * quat
        tilt = tilt_deg_rows(quat, qq)
        target = pos + rot[:, 1]
        err = goal - pos
        err[2] = 0.0
        door_q = None
    else:
        qd, dq = st[sl["door_q"]], st[sl["door_v"]]
        door_q = qd
        axis, anchor = at(env._door_np["axis"]), at(env._door_np["anchor"])
        # the handle and the target, rotated about the hinge in one pass
        swung = rotate_about_parts_rows(at(env._door_axis2), np.cos(qd), np.sin(qd), at(env._door_lever),
                                        at(env._door_kxv), at(env._door_kv))
        pos = anchor + swung[:, 0]
        ang = axis * dq
        vel = cross_rows(ang, pos - anchor)
        h = qd / 2  # door orientation: the hinge rotation (axis-angle quaternion) times the q = 0 one
        quat = quat_mul_const_rows(np.cos(h), axis * np.sin(h), at(env._door_quat0_terms))
        tilt = np.zeros(n)
        pw = anchor + swung[:, 1]
        target = np.where(at(nb["target_on_door"])[None], pw, pts)  # casing frame = world
        err = goal - pos
    rows = dict(base=base, yaw=yaw, blv=blv, yaw_rate=bv[2], q=q, dq=st[sl["arm_v"]], pos=pos, quat=quat,
                vel=vel, ang=ang, tilt=tilt, target=target, err=err, door_q=door_q, qq=qq)
    if ee is not None:
        rows["ee"] = ee
    return rows, (cy, sy)


def goal_distance(env) -> np.ndarray:
    """(N,) the values of ``goal_err.norm(dim=1)``, once a step (several reward terms share it)."""
    d = env._cache.get("goal_distance")
    if d is None:
        d = env._cache["goal_distance"] = norm_rows(env._rows["err"])
    return d


def ee_target_distance(env) -> np.ndarray:
    """(N,) the values of ``(ee_pos - target_pos).norm(dim=1)``, once a step (reward and log share it)."""
    d = env._cache.get("ee_target_distance")
    if d is None:
        r = env._rows
        d = env._cache["ee_target_distance"] = norm_rows(r["ee"] - r["target"])
    return d


def init_door(env, base_models: list[mujoco.MjModel]) -> None:
    """Per-env door geometry at q = 0: hinge anchor/axis, door frame, handle, open-handle goal."""
    N = env.num_envs
    anchors, axes, pos0, rot0, handles, fronts = [], [], [], [], [], []
    for m in base_models:
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        j = m.joint("door_hinge").id
        db = m.body("door").id
        anchors.append(d.xanchor[j].copy())
        axes.append(d.xaxis[j].copy())
        pos0.append(d.xpos[db].copy())
        rot0.append(d.xquat[db].copy())
        h = m.geom("handle").id
        handles.append(d.xmat[db].reshape(3, 3).T @ (d.geom_xpos[h] - d.xpos[db]))
        fronts.append(S.door_front(m))
        env.door_range = float(m.jnt_range[j, 1])
    idx = env.env_variant
    t = lambda a: torch.tensor(np.stack(a), dtype=torch.float64)[idx]  # noqa: E731
    env.door_anchor, env.door_axis, env.door_pos0, env.door_quat0 = t(anchors), t(axes), t(pos0), t(rot0)
    env.door_handle_local, env.door_front = t(handles), t(fronts)
    # open-door sign: the hinge direction that swings the handle towards the front
    hw = env.door_pos0 + quat_rotate(env.door_quat0, env.door_handle_local)
    env.door_handle0 = hw
    test = env._door_point(hw, torch.full((N,), 0.3, dtype=torch.float64))
    ok = ((test - hw)[:, :2] * env.door_front[:, :2]).sum(1) > 0
    if not bool(ok.all()):
        raise ValueError("door_hinge must open towards the dishwasher's front for positive angles")
    env.door_goal = env._door_point(hw, torch.full((N,), env.door_range, dtype=torch.float64))
    rows = lambda x: np.ascontiguousarray(x.numpy().T)  # noqa: E731
    env._door_np = {"axis": rows(env.door_axis), "anchor": rows(env.door_anchor), "handle0": rows(hw),
                     "pos0": rows(env.door_pos0), "quat0": rows(env.door_quat0)}
    # What _update_derived needs per step, precomputed: the two points that swing with the door,
    # relative to the hinge anchor in their q = 0 pose ([:, 0] the handle, fixed; [:, 1] the
    # contact target, set at each reset), their angle-free Rodrigues parts, and the door frame's
    # q = 0 orientation as the right factor of a quaternion product.
    env._door_lever = np.zeros((3, 2, N))
    env._door_lever[:, 0] = env._door_np["handle0"] - env._door_np["anchor"]
    env._door_axis2 = env._door_np["axis"][:, None]  # (3, 1, N): broadcasts over the two points
    env._door_kxv, env._door_kv = rodrigues_parts_rows(env._door_axis2, env._door_lever)
    env._door_quat0_terms = quat_mul_terms(env._door_np["quat0"])
    env.door_len = (hw - env.door_anchor).norm(dim=1)


class _Rows(dict):
    """The env's derived rows of one step; ``"ee"`` (the hook site) is computed on first access when
    the env did not need it (after a reset)."""

    def __init__(self, fk: ArmFK, **rows: Any):
        super().__init__(rows)
        self.fk = fk

    def __missing__(self, key: str) -> np.ndarray:
        if key != "ee":
            raise KeyError(key)
        ee = self["ee"] = arm_site_yaw_rows(self.fk, self["base"], self["yaw"], self["q"])[0]
        return ee


def state_slices(info: S.SceneInfo) -> dict[str, Any]:
    """Contiguous slices (or ints) into a full-physics state row for each quantity the env reads."""

    def run(idx, off):
        idx = np.asarray(idx) + off
        if not (np.diff(idx) == 1).all():
            raise ValueError(f"state indices {idx} are not contiguous")
        return slice(int(idx[0]), int(idx[-1]) + 1)

    q, v = info.s_qpos, info.s_qvel
    out = {"base_q": run(info.base_qpos, q), "base_v": run(info.base_dof, v), "arm_q": run(info.arm_qpos, q),
           "arm_v": run(info.arm_dof, v)}
    if info.kind == "free":
        out.update(obj_pos=run(info.obj_qpos[:3], q), obj_quat=run(info.obj_qpos[3:], q),
                   obj_linvel=run(info.obj_dof[:3], v), obj_angvel=run(info.obj_dof[3:], v))
    else:
        out.update(door_q=int(info.obj_qpos[0] + q), door_v=int(info.obj_dof[0] + v))
    return out
