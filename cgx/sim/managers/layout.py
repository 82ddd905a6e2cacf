"""The env's layout: one compiled model per object variant, the envs laid out so that every group
of structurally identical models is one contiguous slice (one ``mujoco.rollout`` call each), and
the per-env constants (contact candidates, footprint radii, which state columns a reset writes).
"""

from __future__ import annotations

import numpy as np
import torch

from cgx.sim import robot as R
from cgx.sim import scene as S
from cgx.sim.kinematics import ArmFK
from cgx.sim.managers import derived
from cgx.sim.physics import make_physics


def build(env, objects: list, params: R.RobotParams, sim_threads: int, backend: str = "rollout") -> list:
    """Compile the objects' scenes, lay the envs out by (structure group, variant) and start the
    physics backend on them; returns the compiled per-variant models."""
    N = env.num_envs
    base_models = [S.compile_scene(o.xml_path, params) for o in objects]
    for m in base_models:  # before the backend copies them
        m.opt.timestep = env.physics_dt
        m.geom_friction[m.geom("floor").id, 0] = env.spec.sim["floor_friction"]  # TaskSpec.floor_friction
    infos = [S.scene_info(m) for m in base_models]
    kinds = {i.kind for i in infos}
    if len(kinds) != 1 or len({i.nstate for i in infos}) != 1:
        raise ValueError("all objects of a task must share the joint layout (free or door)")
    env.info = info = infos[0]
    env.kind = info.kind
    if len({tuple(i.object_bodies) for i in infos}) != 1:
        raise ValueError("all objects of a task must have the same object bodies (mass randomisation)")
    counts = np.full(len(objects), N // len(objects))
    extra = torch.randperm(len(objects), generator=env.gen)[: N % len(objects)].numpy()
    counts[extra] += 1
    sigs = sorted({i.signature for i in infos}, key=repr)
    order = sorted(range(len(objects)), key=lambda v: (sigs.index(infos[v].signature), v))
    env.env_variant = torch.tensor(np.repeat(order, counts[order]), dtype=torch.long)
    env._variant_models, env._variant_infos = base_models, infos
    env.physics = make_physics(backend, base_models, env.env_variant.tolist(), [i.signature for i in infos],
                               env.substeps, sim_threads=sim_threads, device=env.device)
    env.models = env.physics.models
    return base_models


def constants(env, objects: list, params: R.RobotParams, base_models: list) -> None:
    """The arm's kinematics and limits, each env's contact candidates and footprint radius, and the
    index sets the resets and the derived pass use (made once)."""
    N, info = env.num_envs, env.info
    env.fk = ArmFK(base_models[0])
    env.arm_q_default = torch.tensor(params.default_arm, dtype=torch.float64)
    env.arm_range = torch.tensor(params.joint_ranges, dtype=torch.float64)
    pts = [torch.tensor(o.points, dtype=torch.float64) for o in objects]
    k = max(p.shape[0] for p in pts)
    env.points = torch.zeros(N, k, 3, dtype=torch.float64)
    env.npoints = torch.zeros(N, dtype=torch.long)
    for v, p in enumerate(pts):
        mask = env.env_variant == v
        env.points[mask, : p.shape[0]] = p
        env.npoints[mask] = p.shape[0]
    env.point_on_door = torch.zeros(N, k, dtype=torch.bool)
    for v, o in enumerate(objects):
        env.point_on_door[env.env_variant == v, : len(o.bodies)] = torch.tensor(o.bodies == "door")
    env.obj_radius = torch.tensor([objects[v].radius for v in env.env_variant.tolist()], dtype=torch.float64)
    env._sl = derived.state_slices(info)
    bq0, bv0 = env._sl["base_q"].start, env._sl["base_v"].start
    env._base_rows = [bq0, bq0 + 1, bq0 + 3, bv0, bv0 + 1, bv0 + 3]
    env._ep_len_t = env._ep_len_np = None
    qp0 = info.s_qpos  # state columns a reset writes, as ints / an index array (made once)
    env._reset_ix = {"base_xy_yaw": [int(qp0 + i) for i in info.base_qpos[:3]]}
    if env.kind == "free":
        env._reset_ix.update(obj_xy_qxy=qp0 + info.obj_qpos[[0, 1, 4, 5]], obj_qw=int(qp0 + info.obj_qpos[3]),
                              obj_qz=int(qp0 + info.obj_qpos[6]))
    else:
        env._reset_ix["door_q"] = int(qp0 + info.obj_qpos[0])
    env._qvel_slice = slice(info.s_qvel, info.s_qvel + info.nv)
    env._xy_mask = torch.tensor([1.0, 1.0, 0.0], dtype=torch.float64)
    env.target_local = torch.zeros(N, 3, dtype=torch.float64)
    env.target_on_door = torch.zeros(N, dtype=torch.bool)
    env._arange = torch.arange(N)
    env._scale_consts = R.scale_constants(params)
    env._scale_consts_np = tuple(c.numpy() for c in env._scale_consts)
    env._zeros = torch.zeros(N, dtype=torch.float64)
    env._gravity_col = np.array([[0.0], [0.0], [-1.0]])
    env._arm_q_default_col = np.asarray(params.default_arm, dtype=float)[:, None]
    env._arm_q_default_np = env.arm_q_default.numpy()
    env._arm_lo_np, env._arm_hi_np = env.arm_range[:, 0].numpy(), env.arm_range[:, 1].numpy()
