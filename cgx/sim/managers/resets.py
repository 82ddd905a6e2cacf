"""Resets and randomisation (the task's ``events``): new episodes for some envs, and the object
and base masses and frictions each reset draws, written into the physics backend's models.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
import torch
from tensordict import TensorDict

from cgx.sim.kinematics import quat_rotate_rows, rodrigues_parts_rows, norm_rows
from cgx.sim.mdp import events


def reset_with(env, env_ids: torch.Tensor | None = None, *, goals: Any = None, robot_pose: Any = None,
                object_yaw: Any = None, arm_q: Any = None, contact_index: Any = None, friction: Any = None,
                mass: Any = None, rows_current: bool = False) -> TensorDict:
    """:meth:`reset_with`; ``rows_current``: the derived rows hold every env's current state (as
    in ``step``, right after its derived pass), so only the reset envs' columns are recomputed."""
    ids = torch.arange(env.num_envs) if env_ids is None else torch.as_tensor(env_ids, dtype=torch.long).reshape(-1)
    n = ids.numel()
    if n == 0:
        return env._obs
    idn = ids.numpy()
    nb = env._np
    ev = env.spec.events  # the task's reset and randomisation params (cgx.sim.tasks.spec)
    ro, rr = ev["reset_object"].params, ev["reset_robot"].params
    f64 = lambda x: torch.as_tensor(x, dtype=torch.float64).detach().cpu().numpy()  # noqa: E731
    free = env.kind == "free"
    pi = math.pi
    # every uniform this reset needs (object yaw; goal radius, angle; robot distance, bearing, yaw
    # noise; arm; contact point; friction; mass; base mass), from one generator call
    draw_yaw = free and object_yaw is None and ro["random_yaw"]
    u = events.draws(env.gen, {"yaw": n * draw_yaw, "goal": 2 * n * (free and goals is None),
                                "robot": 3 * n * (robot_pose is None), "arm": 6 * n * (arm_q is None),
                                "contact": n * (contact_index is None), "friction": n * (friction is None),
                                "mass": n * (mass is None), "base_mass": n})
    st = nb["default_states"][idn]  # a copy (advanced index)
    # angles whose cos/sin this reset needs, gathered for one torch.cos and one torch.sin call
    # (torch's cos/sin give each element the same value whatever else is in the tensor)
    angles: list[np.ndarray] = []
    bearing_centre = None
    if free:
        yaw = f64(object_yaw).reshape(n) if object_yaw is not None else (
            events.uniform(-pi, pi, u["yaw"]) if draw_yaw else np.zeros(n))
        angles.append(yaw / 2)
        if goals is None:  # in a disk around the origin
            gr, ga = events.goal_in_disk(*np.split(u["goal"], 2), ro["goal_radius"])
            angles.append(ga)
        else:
            gxy = f64(goals).reshape(n, 2)
        clearance = nb["obj_radius"][idn] + rr["clearance"]
        bearing = (-pi, pi)
        if rr["behind_deg"] is not None and robot_pose is None:
            # start on the object's far side from the goal: the goal first, then the robot's bearing
            c, s = events.cos_sin(angles)
            angles = []
            if goals is None:
                gxy = np.stack([0.0 + gr * c[1], 0.0 + gr * s[1]], axis=1)  # centre (0, 0) + ...
            half = math.radians(rr["behind_deg"])
            g2 = torch.from_numpy(gxy)  # (n, 2): atan2 of its strided columns, as the events path takes it
            bearing, bearing_centre = (-half, half), (torch.atan2(g2[:, 1], g2[:, 0]) + math.pi).numpy()
    else:
        front = env.door_front.numpy()[idn]
        fa = torch.atan2(torch.from_numpy(np.ascontiguousarray(front[:, 1])), torch.from_numpy(np.ascontiguousarray(front[:, 0])))
        clearance = nb["obj_radius"][idn] + env.door_len.numpy()[idn] + 0.45
        bearing = (0.0, 0.0)  # in front of the door, facing it (rotated by fa below)
    if robot_pose is None:
        dist, bear, ryaw = events.robot_near_object(*np.split(u["robot"], 3), clearance, rr["spread"], rr["yaw_noise"],
                                                    bearing, bearing_centre)
        angles += [bear, ryaw]
    if angles:
        c2, s2 = events.cos_sin(angles)
        c, s = (c2, s2) if bearing_centre is None else (c + c2, s + s2)  # lists: [yaw/2, goal angle,] bear, ryaw
    if free:
        ix = env._reset_ix
        st[:, ix["obj_xy_qxy"]] = 0.0
        st[:, ix["obj_qw"]] = c[0]
        st[:, ix["obj_qz"]] = s[0]
        if goals is None and bearing_centre is None:
            gxy = np.stack([0.0 + gr * c[1], 0.0 + gr * s[1]], axis=1)  # centre (0, 0) + ...
        nb["goal"][idn, :2] = gxy
        nb["goal"][idn, 2] = 0.0
    else:
        st[:, env._reset_ix["door_q"]] = 0.0
        nb["goal"][idn] = env.door_goal.numpy()[idn]
    # robot
    if robot_pose is not None:
        rp = f64(robot_pose).reshape(n, 3)
        bx, by, byaw = rp[:, 0], rp[:, 1], rp[:, 2]
    else:
        bx, by = dist * c[-2], dist * s[-2]
        byaw = torch.atan2(torch.from_numpy(s[-1]), torch.from_numpy(c[-1]))
        if not free:  # rotate the pose about the dishwasher by the door's facing angle
            cf, sf = torch.cos(fa).numpy(), torch.sin(fa).numpy()
            bx, by = bx * cf - by * sf, bx * sf + by * cf
            y = byaw + fa
            byaw = torch.atan2(torch.sin(y), torch.cos(y))
        byaw = byaw.numpy()
    b = env._reset_ix["base_xy_yaw"]
    st[:, b[0]], st[:, b[1]], st[:, b[2]] = bx, by, byaw
    if arm_q is not None:
        q = f64(arm_q).reshape(n, 6)
    else:
        q = env._arm_q_default_np + rr["arm_noise"] * (2 * u["arm"].reshape(n, 6) - 1)
    q = np.maximum(np.minimum(q, env._arm_hi_np), env._arm_lo_np)
    st[:, env._sl["arm_q"]] = q  # the arm's qpos columns (a contiguous run: derived.state_slices checks)
    # arm actuators are position servos on ctrl; base filter states start at rest
    env.state[idn] = st
    # exploration target and physics randomisation
    if contact_index is not None:
        ti = f64(contact_index).astype(np.int64).reshape(n)
    else:
        ti = events.choose(u["contact"], nb["npoints"][idn])
    nb["target_idx"][idn] = ti
    nb["target_local"][idn] = nb["points"][idn, ti]
    nb["target_on_door"][idn] = nb["point_on_door"][idn, ti]
    if not free:
        dn = env._door_np
        p0 = dn["pos0"][:, idn] + quat_rotate_rows(dn["quat0"][:, idn], nb["target_local"][idn].T)
        env._door_lever[:, 1, idn] = lever = p0 - dn["anchor"][:, idn]
        kxv, kv = rodrigues_parts_rows(dn["axis"][:, idn], lever)
        env._door_kxv[:, 1, idn], env._door_kv[1, idn] = kxv, kv
    fric, rm = ev["randomize_friction"].params, ev["randomize_mass"].params
    fr = f64(friction).reshape(n) if friction is not None else events.uniform(*fric["range"], u["friction"])
    ms = f64(mass).reshape(n) if mass is not None else events.uniform(*rm["range"], u["mass"])
    bm = env.base_mass0 + events.uniform(-rm["base_mass_delta"], rm["base_mass_delta"], u["base_mass"])
    env._write_models(idn, fr, ms, bm)
    nb["obj_friction"][idn], nb["obj_mass"][idn] = fr, ms
    # episode buffers
    env.episode_length_buf.numpy()[idn] = 0
    for k in ("act", "prev", "raw", "ep_sums", "max_tilt", "limit_frac_sum", "near_limit_steps", "door_max"):
        nb[k][idn] = 0.0
    for k in ("collided", "tipped"):
        nb[k][idn] = False
    env._contact_np[idn] = False
    nb["first_entry"][idn] = math.nan
    if n == env.num_envs or not rows_current:
        env._update_derived(with_ee=False)  # the hook position is computed if someone asks for it
    else:  # only the reset envs' state changed since this step's derived pass
        env._update_derived_at(idn)
    r = env._rows
    nb["obj_start"][idn] = r["pos"][:, idn].T
    nb["goal_dist0"][idn] = norm_rows(r["err"][:, idn])
    env._obs = env._observe(idn, advance=rows_current)  # rows_current: a reset inside step
    return env._obs


def write_models(env, ids: np.ndarray, friction: np.ndarray, mass: np.ndarray, base_mass: np.ndarray) -> None:
    """Mass and friction randomisation of the reset envs: the values for all of them at once (the
    same IEEE products and quotients as per env), written by the backend
    (``RolloutPhysics.write_object_params``)."""
    s = base_mass / env.base_mass0
    base_m = env.base_mass0 * s  # (n,)
    base_i = env.base_inertia0 * s[:, None]  # (n, 3)
    if env.kind == "free":
        scale = mass / env._obj_mass_sum0_np[ids]
        masses = np.concatenate([env._obj_body_mass0_np[ids] * scale[:, None], base_m[:, None]], axis=1)
        inertias = np.concatenate([env._obj_body_inertia0_np[ids] * scale[:, None, None], base_i[:, None]], axis=1)
    else:
        masses, inertias = base_m[:, None], base_i[:, None]
    env.physics.write_object_params(ids, friction, masses, inertias)


def init_model_constants(env, base_models: list[mujoco.MjModel]) -> None:
    info = env.info
    m0 = base_models[0]
    env.base_mass0 = float(m0.body_mass[info.base_body])
    env.base_inertia0 = m0.body_inertia[info.base_body].copy()
    # object bodies' nominal mass/inertia per env (mass randomisation rescales them)
    env.obj_body_mass0 = [m.body_mass[info.object_bodies].copy() for m in env.models]
    env.obj_body_inertia0 = [m.body_inertia[info.object_bodies].copy() for m in env.models]
    env.mass_bodies = info.object_bodies if env.kind == "free" else np.array([info.door_body])
    env.obj_mass_sum0 = [max(float(m0.sum()), 1e-9) for m0 in env.obj_body_mass0]
    init_model_views(env)


def init_model_views(env) -> None:
    """Which model entries the randomisation writes: the mass bodies (the object's and the base)
    and each env's object geoms (a slice where they are contiguous)."""
    info = env.info
    bodies = list(env.mass_bodies) + [info.base_body] if env.kind == "free" else [info.base_body]

    def index(idx):
        idx = [int(i) for i in idx]
        if idx == list(range(idx[0], idx[0] + len(idx))):
            return slice(idx[0], idx[0] + len(idx))
        return np.asarray(idx)

    geoms = [index(i.object_geoms) for i in env._variant_infos]  # variants differ in their parts
    env.physics.bind_object_params(index(bodies), [geoms[v] for v in env.env_variant.tolist()])
    env._obj_mass_sum0_np = np.asarray(env.obj_mass_sum0)
    env._obj_body_mass0_np = np.stack(env.obj_body_mass0)
    env._obj_body_inertia0_np = np.stack(env.obj_body_inertia0)
