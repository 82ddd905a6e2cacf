"""Robot + object + floor -> one compiled MuJoCo model per object variant, and where things live in it.

Why one compiled model per variant: models stepped together by one ``mujoco.rollout`` call must be
structurally identical (MuJoCo does not check; a mismatch silently corrupts results), and changing
geometry in place needs derived quantities recomputed. So every object's ``object.xml`` is loaded as
an MjSpec, the robot is added to it, and it is compiled once. Envs are later grouped by the
``signature`` of their compiled model; mass/friction randomisation edits per-env model copies.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from cgx.sim import robot as R

PHYSICS_DT = 0.005
SUBSTEPS = 4
CONTROL_DT = PHYSICS_DT * SUBSTEPS
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass
class SceneInfo:
    """Indices into a compiled scene (identical for every variant of one task)."""

    kind: str  # "free" (box, chair) or "door" (dishwasher)
    nq: int
    nv: int
    nu: int
    na: int
    nstate: int
    nsensordata: int
    base_qpos: np.ndarray  # (4,) x, y, yaw, z
    base_dof: np.ndarray
    arm_qpos: np.ndarray  # (6,)
    arm_dof: np.ndarray
    obj_qpos: np.ndarray  # (7,) free joint, or (1,) door hinge
    obj_dof: np.ndarray  # (6,) or (1,)
    base_body: int
    object_body: int
    door_body: int  # -1 if none
    object_geoms: np.ndarray  # collision geoms of the object (friction randomisation)
    object_bodies: np.ndarray  # bodies of the object subtree (mass randomisation)
    contact_adr: int  # sensordata index of the base-object contact count
    # state layout (mjSTATE_FULLPHYSICS): time, qpos, qvel, act, ...
    s_time: int
    s_qpos: int
    s_qvel: int
    s_act: int
    signature: tuple


def _state_offsets(m: mujoco.MjModel) -> tuple[int, int, int, int]:
    sz = lambda spec: mujoco.mj_stateSize(m, spec)  # noqa: E731
    t = sz(mujoco.mjtState.mjSTATE_TIME)
    q = sz(mujoco.mjtState.mjSTATE_QPOS)
    v = sz(mujoco.mjtState.mjSTATE_QVEL)
    return 0, t, t + q, t + q + v


def build_spec(object_xml: str | Path, params: R.RobotParams = R.DEFAULT_PARAMS) -> mujoco.MjSpec:
    """The scene as an MjSpec: the object file, with the robot, physics options and sensors added."""
    spec = mujoco.MjSpec.from_file(str(object_xml))
    spec.option.timestep = PHYSICS_DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.compiler.degree = False
    # Object collision geoms also collide with the base (bit 2): detected by the contact sensor.
    obj = spec.body("object")
    if obj is None:
        raise ValueError(f"{object_xml}: no body named 'object'")
    for g in obj.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        if g.contype or g.conaffinity:
            g.conaffinity = g.conaffinity | R.BASE_CONTYPE
    R.add_robot(spec, params)
    s = spec.add_sensor()
    s.name = "base_object_contact"
    s.type = mujoco.mjtSensor.mjSENS_CONTACT
    s.objtype, s.objname = mujoco.mjtObj.mjOBJ_BODY, "base"
    s.reftype, s.refname = mujoco.mjtObj.mjOBJ_XBODY, "object"  # XBODY = the object's subtree
    s.intprm = np.array([1, 0, 1])  # data="found", reduce none, num=1
    vis = spec.visual
    vis.global_.offwidth, vis.global_.offheight = 960, 720
    return spec


def compile_scene(object_xml: str | Path, params: R.RobotParams = R.DEFAULT_PARAMS) -> mujoco.MjModel:
    return build_spec(object_xml, params).compile()


def _subtree(m: mujoco.MjModel, root: int) -> np.ndarray:
    ids = [root]
    for b in range(root + 1, m.nbody):
        if m.body_parentid[b] in ids:
            ids.append(b)
    return np.asarray(ids)


def scene_info(m: mujoco.MjModel) -> SceneInfo:
    def jq(name):
        j = m.joint(name)
        return int(m.jnt_qposadr[j.id]), int(m.jnt_dofadr[j.id])

    base = [jq(n) for n in R.BASE_JOINTS]
    arm = [jq(n) for n in R.ARM_JOINTS]
    try:
        fq, fd = jq("object_free")
        kind, obj_q, obj_d = "free", np.arange(fq, fq + 7), np.arange(fd, fd + 6)
        door = -1
    except KeyError:
        hq, hd = jq("door_hinge")
        kind, obj_q, obj_d = "door", np.array([hq]), np.array([hd])
        door = m.body("door").id
    ob = m.body("object").id
    bodies = _subtree(m, ob)
    geoms = np.asarray([g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies and (m.geom_contype[g] or m.geom_conaffinity[g])])
    sid = m.sensor("base_object_contact").id
    t, q, v, a = _state_offsets(m)
    sig = (kind, m.nq, m.nv, m.nu, m.na, m.nbody, m.njnt, m.ngeom, m.nsite, m.nmesh, m.nsensor,
           m.nsensordata, m.neq, m.ntendon, m.nmocap, m.nuserdata, m.ncam, m.nlight,
           mujoco.mj_stateSize(m, STATE_SPEC), m.narena, m.nconmax, m.njmax)
    return SceneInfo(
        kind=kind, nq=m.nq, nv=m.nv, nu=m.nu, na=m.na, nstate=mujoco.mj_stateSize(m, STATE_SPEC),
        nsensordata=m.nsensordata,
        base_qpos=np.array([b[0] for b in base]), base_dof=np.array([b[1] for b in base]),
        arm_qpos=np.array([b[0] for b in arm]), arm_dof=np.array([b[1] for b in arm]),
        obj_qpos=obj_q, obj_dof=obj_d, base_body=m.body("base").id, object_body=ob, door_body=door,
        object_geoms=geoms, object_bodies=bodies, contact_adr=int(m.sensor_adr[sid]),
        s_time=t, s_qpos=q, s_qvel=v, s_act=a, signature=sig,
    )


def default_state(m: mujoco.MjModel, params: R.RobotParams = R.DEFAULT_PARAMS) -> np.ndarray:
    """The full-physics state of the robot standing at the origin at nominal height, arm at default."""
    d = mujoco.MjData(m)
    info = scene_info(m)
    d.qpos[info.base_qpos[3]] = params.nominal_height
    d.qpos[info.arm_qpos] = params.default_arm
    d.act[3] = params.nominal_height
    mujoco.mj_forward(m, d)
    out = np.empty(info.nstate)
    mujoco.mj_getState(m, d, out, STATE_SPEC)
    return out


def door_front(m: mujoco.MjModel) -> np.ndarray:
    """Unit xy direction the dishwasher door faces (from the casing's centre towards the hinge)."""
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    hinge = d.xanchor[m.joint("door_hinge").id]
    ob = m.body("object").id
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == ob and (m.geom_contype[g] or m.geom_conaffinity[g])]
    centre = d.geom_xpos[geoms].mean(axis=0) if geoms else d.xpos[ob]
    v = (hinge - centre)[:2]
    return v / max(np.linalg.norm(v), 1e-9)
