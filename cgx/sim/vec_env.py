"""The vectorised MuJoCo env: an rsl_rl ``VecEnv`` over N envs with reward groups and outcomes.

How a control step runs (``step``), and why it is fast on a CPU:

1. The 10-D action is clipped and scaled to actuator controls (:func:`cgx.sim.robot.scale_actions`),
   written into a preallocated control buffer, the same control for every substep (4 by default;
   the task option ``substeps``).
2. The physics backend (``cgx.sim.physics``) steps every env through the substeps. Backend
   ``rollout``: one ``mujoco.rollout`` call per *structure group* on a reused thread pool, reading
   and writing preallocated numpy buffers (the env's ``state``, ``ctrl``, ``state_out``,
   ``sens_out`` are the backend's). Envs are laid out here so every group of structurally identical
   models is one contiguous slice (models in one rollout call must be structurally identical).
3. Everything else -- kinematics, observations, rewards, terminations, outcomes, resets -- is
   batched over all envs in numpy "rows" (each state component one contiguous row of N values),
   on views of the same buffers: at N = 256 an op costs ~0.4 us in numpy against ~1-3 us in torch,
   and the step makes a few hundred, so this is most of what the env adds to the physics. Torch
   runs where numpy would round differently (tanh, exp, sqrt, cos/sin, sums of more than 3 terms):
   the values are the same as the torch term functions' (tests/sim/test_sim_fast_path.py); the
   torch (N, 3) attributes the term functions read are built from the rows on first access.

Contract (see cgx/sim/tasks/__init__.py): ``group_names``, ``set_group_weights``,
``extras["reward_groups"]`` (N, 3), ``extras["time_outs"]``, ``extras["log"]``, and
``extras["episodes"]`` (one entry per finished episode; outcome precedence in cgx.sim.mdp.outcomes).

Episode ends: ``collision`` and ``tipover`` terminate at once; the time limit truncates
(``time_outs``). Success does not terminate: it is judged at the end (see mdp/outcomes.py).
A physics failure (NaN, MuJoCo's own instability reset, or exploding velocities) resets that env
only, is counted in ``extras["log"]["Physics/resets"]``, is flagged as a time-out (the learner
bootstraps; the failure is the simulator's, not a terminal state) and is not reported as an episode.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import mujoco
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from cgx.contracts import GROUP_NAMES, INITIAL_WEIGHTS, OUTCOMES
from cgx.sim import robot as R
from cgx.sim import scene as S
from cgx.sim.kinematics import (ArmFK, arm_site_yaw_rows, cross_rows, norm_rows, quat_axes_rows, quat_mul_const_rows,
                                quat_mul_terms, quat_rotate, quat_rotate_rows, rodrigues_parts_rows, rotate_about,
                                rotate_about_parts_rows, tilt_deg_rows)
from cgx.sim.mdp import events, observations, outcomes, rewards_fused, terminations
from cgx.sim.physics import RolloutPhysics

DEFAULT_GROUP_WEIGHTS = tuple(INITIAL_WEIGHTS[g] for g in GROUP_NAMES)  # until the learner sets its schedule's
POLICY_OBS_DIM = 42  # one frame of the policy group (observations.POLICY); the critic group adds 11


@dataclass
class RewardTerm:
    name: str
    func: Callable[..., torch.Tensor]
    weight: float
    group: str
    params: dict = field(default_factory=dict)


@dataclass
class TaskSpec:
    """What a task file defines: reward terms and groups, ranges, outcome thresholds."""

    name: str
    rewards: list[RewardTerm]
    episode_length_s: float = 20.0
    goal_radius: float = 2.0
    success_radius: float = 0.2
    min_displacement: float = 0.2
    max_tilt_deg: float = 35.0
    terminate_on_tipover: bool = True
    terminate_on_contact: bool = True  # False: base-object contact is penalised, not an episode end
    friction_range: tuple[float, float] = (0.2, 1.5)
    mass_range: tuple[float, float] = (2.0, 4.0)
    base_mass_delta: float = 5.0
    robot_clearance: float = 0.9  # base centre >= object radius + this from the object centre
    robot_spread: float = 0.5
    robot_yaw_noise: float = 0.6
    arm_noise: float = 0.1
    random_object_yaw: bool = True
    robot_behind_deg: float | None = None  # None: robot anywhere around; else within +-this of the goal's far side
    joint_limit_fraction: bool = False  # record the fraction of arm joints near a limit (dishwasher)
    floor_friction: float = 0.1  # contact friction is the max of the pair: keep the floor's below the object's
    substeps: int = S.SUBSTEPS  # physics steps per control step; the time step is CONTROL_DT / substeps


@dataclass
class ObjectVariant:
    """One object the env can hold: its MJCF and its contact candidates (from cgx.assets)."""

    name: str
    xml_path: Path
    points: np.ndarray  # (K, 3) in the frame of the body named in ``bodies``
    bodies: np.ndarray  # (K,) "object" or "door"
    radius: float  # xy footprint radius about the object origin (spawn clearance)

    @classmethod
    def from_asset(cls, a: Any) -> "ObjectVariant":
        bbox = np.asarray(a.meta.get("bbox", [[-0.3, -0.3, 0], [0.3, 0.3, 0.5]]), dtype=float)
        radius = float(np.max(np.linalg.norm(np.abs(bbox[:, :2]).max(axis=0, keepdims=True), axis=1)))
        return cls(a.name, Path(a.xml_path), np.asarray(a.points, float), np.asarray(a.bodies).astype(str), radius)


class CgxVecEnv(VecEnv):
    """N mobile manipulators, each with its own object model copy, stepped in structure groups."""

    group_names = GROUP_NAMES

    def __init__(self, spec: TaskSpec, objects: list[ObjectVariant], num_envs: int, seed: int = 0,
                 device: str = "cpu", sim_threads: int = 1, params: R.RobotParams = R.DEFAULT_PARAMS,
                 episode_length_s: float | None = None, obs_history: int = 1):
        if not objects:
            raise ValueError("no objects")
        self.spec, self.params, self.objects = spec, params, objects
        self.num_envs, self.num_actions = int(num_envs), R.NUM_ACTIONS
        self.device = str(device)
        self.cfg = {"task": spec.name, "objects": [o.name for o in objects]}
        self.dt = S.CONTROL_DT
        self.substeps = int(spec.substeps)
        if self.substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {spec.substeps}")
        self.physics_dt = S.CONTROL_DT / self.substeps
        self.episode_length_s = float(episode_length_s or spec.episode_length_s)
        self.max_episode_length = int(round(self.episode_length_s / self.dt))
        self.gen = torch.Generator().manual_seed(int(seed))
        N = self.num_envs

        # --- compile one model per object variant; lay envs out by (structure group, variant) ---
        base_models = [S.compile_scene(o.xml_path, params) for o in objects]
        for m in base_models:
            m.opt.timestep = self.physics_dt  # before the per-env copies
        infos = [S.scene_info(m) for m in base_models]
        kinds = {i.kind for i in infos}
        if len(kinds) != 1 or len({i.nstate for i in infos}) != 1:
            raise ValueError("all objects of a task must share the joint layout (free or door)")
        self.info = info = infos[0]
        self.kind = info.kind
        if len({tuple(i.object_bodies) for i in infos}) != 1:
            raise ValueError("all objects of a task must have the same object bodies (mass randomisation)")
        counts = np.full(len(objects), N // len(objects))
        extra = torch.randperm(len(objects), generator=self.gen)[: N % len(objects)].numpy()
        counts[extra] += 1
        sigs = sorted({i.signature for i in infos}, key=repr)
        order = sorted(range(len(objects)), key=lambda v: (sigs.index(infos[v].signature), v))
        self.env_variant = torch.tensor(np.repeat(order, counts[order]), dtype=torch.long)
        self._variant_models, self._variant_infos = base_models, infos
        self.physics = RolloutPhysics(base_models, self.env_variant.tolist(), [i.signature for i in infos],
                                      self.substeps, nthread=sim_threads)
        self.models = self.physics.models
        # --- the backend's buffers (numpy, float64), and torch views of them ---
        self.nstate, self.nu, self.nsens = info.nstate, base_models[0].nu, base_models[0].nsensordata
        if self.physics.nstate != self.nstate:
            raise ValueError(f"physics state size {self.physics.nstate} != the scene's {self.nstate}")
        ph = self.physics
        self.state, self.ctrl, self.state_out, self.sens_out = ph.state, ph.ctrl, ph.state_out, ph.sens_out
        self.state_t = torch.from_numpy(self.state)
        self.ctrl_t = torch.from_numpy(self.ctrl)
        self.default_states = torch.from_numpy(np.stack([S.default_state(base_models[v], params) for v in self.env_variant.tolist()]))

        # robot kinematics and per-env constants
        self.fk = ArmFK(base_models[0])
        self.arm_q_default = torch.tensor(params.default_arm, dtype=torch.float64)
        self.arm_range = torch.tensor(params.joint_ranges, dtype=torch.float64)
        pts = [torch.tensor(o.points, dtype=torch.float64) for o in objects]
        k = max(p.shape[0] for p in pts)
        self.points = torch.zeros(N, k, 3, dtype=torch.float64)
        self.npoints = torch.zeros(N, dtype=torch.long)
        for v, p in enumerate(pts):
            mask = self.env_variant == v
            self.points[mask, : p.shape[0]] = p
            self.npoints[mask] = p.shape[0]
        self.point_on_door = torch.zeros(N, k, dtype=torch.bool)
        for v, o in enumerate(objects):
            self.point_on_door[self.env_variant == v, : len(o.bodies)] = torch.tensor(o.bodies == "door")
        self.obj_radius = torch.tensor([objects[v].radius for v in self.env_variant.tolist()], dtype=torch.float64)
        self._sl = _state_slices(info)
        bq0, bv0 = self._sl["base_q"].start, self._sl["base_v"].start
        self._base_rows = [bq0, bq0 + 1, bq0 + 3, bv0, bv0 + 1, bv0 + 3]
        self._ep_len_t = self._ep_len_np = None
        qp0 = info.s_qpos  # state columns a reset writes, as ints / an index array (made once)
        self._reset_ix = {"base_xy_yaw": [int(qp0 + i) for i in info.base_qpos[:3]]}
        if self.kind == "free":
            self._reset_ix.update(obj_xy_qxy=qp0 + info.obj_qpos[[0, 1, 4, 5]], obj_qw=int(qp0 + info.obj_qpos[3]),
                                  obj_qz=int(qp0 + info.obj_qpos[6]))
        else:
            self._reset_ix["door_q"] = int(qp0 + info.obj_qpos[0])
        self._qvel_slice = slice(info.s_qvel, info.s_qvel + info.nv)
        self._xy_mask = torch.tensor([1.0, 1.0, 0.0], dtype=torch.float64)
        self.target_local = torch.zeros(N, 3, dtype=torch.float64)
        self.target_on_door = torch.zeros(N, dtype=torch.bool)
        self._arange = torch.arange(N)
        self._scale_consts = R.scale_constants(params)
        self._scale_consts_np = tuple(c.numpy() for c in self._scale_consts)
        self._zeros = torch.zeros(N, dtype=torch.float64)
        self._gravity_col = np.array([[0.0], [0.0], [-1.0]])
        self._arm_q_default_col = np.asarray(params.default_arm, dtype=float)[:, None]
        self._arm_q_default_np = self.arm_q_default.numpy()
        self._arm_lo_np, self._arm_hi_np = self.arm_range[:, 0].numpy(), self.arm_range[:, 1].numpy()
        self._obs_buf = np.zeros((53, N))
        self._init_model_constants(base_models)
        if self.kind == "door":
            self._init_door(base_models)

        # --- episode / derived buffers ---
        f64 = dict(dtype=torch.float64)
        self.episode_length_buf = torch.zeros(N, dtype=torch.long)
        self.raw_actions = torch.zeros(N, R.NUM_ACTIONS, **f64)
        self.actions = torch.zeros(N, R.NUM_ACTIONS, **f64)
        self.prev_actions = torch.zeros(N, R.NUM_ACTIONS, **f64)
        self.goal = torch.zeros(N, 3, **f64)
        self.target_idx = torch.zeros(N, dtype=torch.long)
        self.obj_start = torch.zeros(N, 3, **f64)
        self.goal_dist0 = torch.zeros(N, **f64)  # object-goal distance at reset (relative position reward)
        self.obj_mass = torch.zeros(N, **f64)
        self.obj_friction = torch.zeros(N, **f64)
        self._contact_np = np.zeros(N, dtype=bool)  # base-object contact this step (``contact``)
        self.max_tilt = torch.zeros(N, **f64)
        self.collided = torch.zeros(N, dtype=torch.bool)
        self.tipped = torch.zeros(N, dtype=torch.bool)
        self.first_entry = torch.full((N,), math.nan, **f64)
        self.limit_frac_sum = torch.zeros(N, **f64)
        self.term_names = [t.name for t in spec.rewards]
        self.term_groups = torch.tensor([GROUP_NAMES.index(t.group) for t in spec.rewards])
        self.term_weights = torch.tensor([t.weight for t in spec.rewards], **f64)
        self.ep_sums = torch.zeros(N, len(spec.rewards), **f64)
        self._term_scale = self.term_weights * self.dt
        # numpy views of the torch buffers the hot path writes (the env never rebinds these tensors;
        # episode_length_buf is not among them: rsl_rl's runner may replace it)
        self._np = {"raw": self.raw_actions.numpy(), "act": self.actions.numpy(), "prev": self.prev_actions.numpy(),
                    "max_tilt": self.max_tilt.numpy(), "first_entry": self.first_entry.numpy(),
                    "collided": self.collided.numpy(), "tipped": self.tipped.numpy(), "goal": self.goal.numpy(),
                    "target_idx": self.target_idx.numpy(), "target_local": self.target_local.numpy(),
                    "target_on_door": self.target_on_door.numpy(), "obj_start": self.obj_start.numpy(),
                    "goal_dist0": self.goal_dist0.numpy(), "obj_mass": self.obj_mass.numpy(),
                    "obj_friction": self.obj_friction.numpy(), "ep_sums": self.ep_sums.numpy(),
                    "limit_frac_sum": self.limit_frac_sum.numpy(), "default_states": self.default_states.numpy(),
                    "points": self.points.numpy(), "npoints": self.npoints.numpy(),
                    "point_on_door": self.point_on_door.numpy(), "obj_radius": self.obj_radius.numpy()}
        self._group_index = [torch.nonzero(self.term_groups == g).reshape(-1) for g in range(len(GROUP_NAMES))]
        margin = 0.1 * (self.arm_range[:, 1] - self.arm_range[:, 0])  # joint_limit_fraction's bounds, as rows
        self._near_lo = (self.arm_range[:, 0] + margin).numpy()[:, None]
        self._near_hi = (self.arm_range[:, 1] - margin).numpy()[:, None]
        self._group_members = [np.flatnonzero(self.term_groups.numpy() == g).tolist() for g in range(len(GROUP_NAMES))]
        self._term_scale_col = self._term_scale.numpy()[:, None]
        self._rewards = rewards_fused.RewardEvaluator()
        self._world = np.zeros((3, 8, N))  # the 8 world-frame vectors of the observation (see _compute_obs)
        self._cache: dict[str, Any] = {}
        self._rows: dict[str, np.ndarray] = {}
        self.group_weights = torch.tensor(DEFAULT_GROUP_WEIGHTS, dtype=torch.float32)
        self.physics_resets_total = 0
        self.keep_final_obs = False  # step's extras["final_obs"] (see _final_obs)
        self.obs_history = max(1, int(obs_history or 1))
        self._history: torch.Tensor | None = None  # (N, obs_history, POLICY_OBS_DIM) policy frames, newest first
        self.reset_with(torch.arange(N))
        self._empty_records = {k: v[:0].clone() for k, v in self._episode_records(torch.arange(1)).items()}

    # ------------------------------------------------------------------ construction helpers
    def _init_model_constants(self, base_models: list[mujoco.MjModel]) -> None:
        info = self.info
        for m in base_models + self.models:  # floor friction (see TaskSpec.floor_friction)
            m.geom_friction[m.geom("floor").id, 0] = self.spec.floor_friction
        m0 = base_models[0]
        self.base_mass0 = float(m0.body_mass[info.base_body])
        self.base_inertia0 = m0.body_inertia[info.base_body].copy()
        # object bodies' nominal mass/inertia per env (mass randomisation rescales them)
        self.obj_body_mass0 = [m.body_mass[info.object_bodies].copy() for m in self.models]
        self.obj_body_inertia0 = [m.body_inertia[info.object_bodies].copy() for m in self.models]
        self.mass_bodies = info.object_bodies if self.kind == "free" else np.array([info.door_body])
        self.obj_mass_sum0 = [max(float(m0.sum()), 1e-9) for m0 in self.obj_body_mass0]
        self._init_model_views()

    def _init_door(self, base_models: list[mujoco.MjModel]) -> None:
        """Per-env door geometry at q = 0: hinge anchor/axis, door frame, handle, open-handle goal."""
        N = self.num_envs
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
            self.door_range = float(m.jnt_range[j, 1])
        idx = self.env_variant
        t = lambda a: torch.tensor(np.stack(a), dtype=torch.float64)[idx]  # noqa: E731
        self.door_anchor, self.door_axis, self.door_pos0, self.door_quat0 = t(anchors), t(axes), t(pos0), t(rot0)
        self.door_handle_local, self.door_front = t(handles), t(fronts)
        # open-door sign: the hinge direction that swings the handle towards the front
        hw = self.door_pos0 + quat_rotate(self.door_quat0, self.door_handle_local)
        self.door_handle0 = hw
        test = self._door_point(hw, torch.full((N,), 0.3, dtype=torch.float64))
        ok = ((test - hw)[:, :2] * self.door_front[:, :2]).sum(1) > 0
        if not bool(ok.all()):
            raise ValueError("door_hinge must open towards the dishwasher's front for positive angles")
        self.door_goal = self._door_point(hw, torch.full((N,), self.door_range, dtype=torch.float64))
        rows = lambda x: np.ascontiguousarray(x.numpy().T)  # noqa: E731
        self._door_np = {"axis": rows(self.door_axis), "anchor": rows(self.door_anchor), "handle0": rows(hw),
                         "pos0": rows(self.door_pos0), "quat0": rows(self.door_quat0)}
        # What _update_derived needs per step, precomputed: the two points that swing with the door,
        # relative to the hinge anchor in their q = 0 pose ([:, 0] the handle, fixed; [:, 1] the
        # contact target, set at each reset), their angle-free Rodrigues parts, and the door frame's
        # q = 0 orientation as the right factor of a quaternion product.
        self._door_lever = np.zeros((3, 2, N))
        self._door_lever[:, 0] = self._door_np["handle0"] - self._door_np["anchor"]
        self._door_axis2 = self._door_np["axis"][:, None]  # (3, 1, N): broadcasts over the two points
        self._door_kxv, self._door_kv = rodrigues_parts_rows(self._door_axis2, self._door_lever)
        self._door_quat0_terms = quat_mul_terms(self._door_np["quat0"])
        self.door_len = (hw - self.door_anchor).norm(dim=1)

    def _door_point(self, x0: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        """World point ``x0`` (given at q = 0) rotated with the door to angle q (per env)."""
        return self.door_anchor + rotate_about(self.door_axis, q, x0 - self.door_anchor)

    # ------------------------------------------------------------------ rsl_rl interface
    def set_group_weights(self, w: torch.Tensor) -> None:
        self.group_weights = torch.as_tensor(w, dtype=torch.float32).reshape(3).clone()

    def get_observations(self) -> TensorDict:
        return self._obs if self.device == "cpu" else self._obs.to(self.device)

    def step(self, actions: torch.Tensor):
        # actions -> controls (numpy views of the torch action buffers)
        nb = self._np
        nb["raw"][:] = actions.detach().cpu().numpy()
        nb["prev"][:] = nb["act"]
        np.minimum(np.maximum(nb["raw"], -1.0, out=nb["act"]), 1.0, out=nb["act"])  # = np.clip, without its wrapper
        c, s = self._yaw_cs_np
        self.ctrl[:] = R.scale_actions_np(nb["act"], c, s, self._scale_consts_np, clip=False)[:, None, :]
        t0 = self.state[:, 0].copy()
        self._physics()
        self.state[:] = self.state_out[:, -1]
        contact = self.sens_out[:, :, self.info.contact_adr].max(axis=1) > 0.5
        st = np.ascontiguousarray(self.state.T)  # (nstate, N): every state component one contiguous row
        bad_np = self._diverged(t0, st)
        any_bad = bool(bad_np.any())
        if any_bad:
            self.state[bad_np] = nb["default_states"][bad_np]
            contact[bad_np] = False
            st = np.ascontiguousarray(self.state.T)
        self._contact_np = contact
        if self.episode_length_buf is not self._ep_len_t:  # rsl_rl's runner may rebind it
            self._ep_len_t, self._ep_len_np = self.episode_length_buf, self.episode_length_buf.numpy()
        ep_len = self._ep_len_np
        ep_len += 1
        self._update_derived(st)

        # rewards: term x weight x dt, summed per group in term order (what torch's (N, T) @ one-hot
        # (T, 3) gave: tests/sim check it), all as (T, N) rows; the terms by their fused kernels
        terms = self._rewards.rows(self, self.spec.rewards)
        if any_bad:
            terms[:, bad_np] = 0.0
        scaled = terms * self._term_scale_col
        nb["ep_sums"] += scaled.T
        groups = np.zeros((len(GROUP_NAMES), self.num_envs))
        for g, members in enumerate(self._group_members):
            for k in members:
                groups[g] += scaled[k]
        groups32 = torch.from_numpy(np.ascontiguousarray(groups.T, dtype=np.float32))  # (N, 3), as groups.float()

        # episode statistics and terminations (numpy views of the torch buffers)
        r = self._rows
        tilt = r["tilt"]
        np.maximum(nb["max_tilt"], tilt, out=nb["max_tilt"])
        err = r["err"]
        inside = (err * err).sum(axis=0) < self.spec.success_radius ** 2
        fe = nb["first_entry"]
        newly = inside & np.isnan(fe)
        if newly.any():
            fe[newly] = ep_len[newly] * self.dt
        if self.spec.joint_limit_fraction:  # joint_limit_fraction() on the rows
            q = r["q"]
            near = (q < self._near_lo) | (q > self._near_hi)
            nb["limit_frac_sum"] += near.sum(axis=0) / 6.0
        # the termination terms of cgx.sim.mdp.terminations (base_object_contact, object_tipped,
        # time_out), evaluated on the numpy rows
        tipover = tilt > self.spec.max_tilt_deg if self.kind == "free" else np.zeros_like(contact)
        nb["collided"] |= contact
        nb["tipped"] |= tipover
        terminated = contact.copy() if self.spec.terminate_on_contact else np.zeros_like(contact)
        if self.spec.terminate_on_tipover:
            terminated |= tipover
        terminated &= ~bad_np
        time_outs_np = terminations.truncated(ep_len >= self.max_episode_length, terminated, bad_np)
        dones_np = terminated | time_outs_np
        time_outs = torch.from_numpy(time_outs_np)

        extras: dict[str, Any] = {"reward_groups": groups32, "time_outs": time_outs}
        nbad = int(bad_np.sum()) if any_bad else 0
        log: dict[str, float] = {"Physics/resets": float(nbad)}
        # per-step mean hook-to-contact-target distance: whether exploration brings the hook to the object
        # (numpy's pairwise mean: within ~1e-16 relative of torch's, which costs a cold torch reduction)
        log["Metrics/ee_target_distance"] = float(self._ee_target_distance().mean())
        self.physics_resets_total += nbad
        finished_np = np.flatnonzero(dones_np & ~bad_np) if any_bad else np.flatnonzero(dones_np)
        extras["episodes"] = self._episode_records(torch.from_numpy(finished_np)) if finished_np.size else dict(self._empty_records)
        if finished_np.size:
            # each mean as torch takes it of a contiguous 1-D tensor (rows of a contiguous 2-D one
            # reduce the same way), so the logged floats are what per-term torch means gave; the
            # T term rows and the 3 group rows are one (T + 3, E) tensor, one mean call. A group's
            # episode sums: torch's sum over the group's term columns gathered into one contiguous
            # (E, k) tensor (index_select: the tensor a boolean column mask gives, without its nonzero)
            sums_np = nb["ep_sums"][finished_np]  # (E, T), a copy
            sums = torch.from_numpy(sums_np)
            T = sums_np.shape[1]
            rows = np.empty((T + len(GROUP_NAMES), finished_np.size))
            rows[:T] = sums_np.T
            for g, idx in enumerate(self._group_index):
                rows[T + g] = torch.index_select(sums, 1, idx).sum(1).numpy()
            means = torch.from_numpy(rows).mean(dim=1).tolist()
            for name, v in zip(self.term_names, means[:T]):
                log[f"Episode_Reward/{name}"] = v
            for gname, v in zip(GROUP_NAMES, means[T:]):
                log[f"Episode_Group/{gname}"] = v
            counts = np.bincount(extras["episodes"]["outcome"].numpy(), minlength=len(OUTCOMES))
            e = np.float32(finished_np.size)
            for name, c in zip(OUTCOMES, counts.tolist()):
                log[f"Episode_Outcome/{name}"] = float(np.float32(c) / e)  # = the float32 mean of oc == k
        extras["log"] = log
        if self.keep_final_obs and dones_np.any():
            extras["final_obs"] = self._final_obs(np.flatnonzero(dones_np))
        if dones_np.any():
            self._reset_with(torch.from_numpy(np.flatnonzero(dones_np)), rows_current=True)
        else:
            self._obs = self._observe(None, advance=True)
        rew = groups32 @ self.group_weights
        dones = torch.from_numpy(dones_np.astype(np.int64))
        if self.device != "cpu":  # the physics and the bookkeeping stay on the CPU
            extras["reward_groups"], extras["time_outs"] = extras["reward_groups"].to(self.device), extras["time_outs"].to(self.device)
            return self._obs.to(self.device), rew.to(self.device), dones.to(self.device), extras
        return self._obs, rew, dones, extras

    # ------------------------------------------------------------------ physics
    def _physics(self) -> None:
        self.physics.step()

    def _diverged(self, t0: np.ndarray, st: np.ndarray | None = None) -> np.ndarray:
        """NaN/inf state, MuJoCo's internal instability reset (time jumps back), or exploding velocity.

        ``st``: the state in rows layout (nstate, N) if the caller has it (reductions over rows are
        cheaper than over the (N, nstate) buffer's columns)."""
        st = np.ascontiguousarray(self.state.T) if st is None else st
        with np.errstate(invalid="ignore"):
            ok = np.abs(st[self._qvel_slice]).max(axis=0) < 100.0  # not exploding (False for NaN too)
        ok &= np.isfinite(st.sum(axis=0))  # a NaN/inf anywhere poisons the sum
        ok &= np.abs(st[0] - (t0 + S.CONTROL_DT)) <= 0.5 * self.physics_dt  # no instability reset inside
        return ~ok

    # ------------------------------------------------------------------ derived state
    def _update_derived(self, st: np.ndarray | None = None, with_ee: bool = True) -> None:
        """Kinematic quantities every term reads, from the state buffer (``st``: it in rows layout).

        Computed in numpy "rows" layout (cgx.sim.kinematics ``*_rows``: every component one
        contiguous row) into ``self._rows``: at N = 256 a numpy op costs ~0.4 us, a torch op
        ~1-2.5 us, a torch advanced index ~8 us and a batched 3x3 matmul ~14 us. The torch (N, 3)
        attributes the term functions read (``obj_pos``, ``goal_err``, ``ee_pos``, ...) are built
        from these rows on first access in a step (see ``_derived``), so the fused hot path never
        pays for them.
        """
        st = np.ascontiguousarray(self.state.T) if st is None else st
        self._cache = {}
        rows, self._yaw_cs_np = self._derive(st, None, with_ee)
        self._rows = _Rows(self.fk, **rows)

    def _update_derived_at(self, idn: np.ndarray) -> None:
        """:meth:`_update_derived` for the envs ``idn`` only (after their reset): the other envs'
        state has not changed since this step's full pass, so only these columns are recomputed and
        written into the rows. Every derived value is elementwise in the env (the same expression per
        column, whatever the other columns hold), so the rows are the full pass's values (the
        sim tests and the 300-step dumps compare them). The hook site is dropped: it is recomputed
        for all envs if someone asks before the next step (as after a full reset)."""
        self._cache = {}
        st = np.ascontiguousarray(self.state[idn].T)
        sub, (cy, sy) = self._derive(st, idn, with_ee=False)
        r = self._rows
        r.pop("ee", None)
        for key, v in sub.items():
            if v is not None:
                r[key][..., idn] = v
        self._yaw_cs_np[0][idn] = cy
        self._yaw_cs_np[1][idn] = sy

    def _derive(self, st: np.ndarray, idn: np.ndarray | None, with_ee: bool) -> tuple[dict, tuple]:
        """The derived rows of the state columns ``st`` (nstate, n): all envs (``idn`` None) or the
        envs ``idn`` (their per-env constants gathered); returns (rows, (cos yaw, sin yaw))."""
        sl = self._sl
        n = st.shape[1]
        at = (lambda a: a) if idn is None else (lambda a: a[..., idn])  # noqa: E731  per-env constants
        bq, bv = st[sl["base_q"]], st[sl["base_v"]]
        base_blv = st[self._base_rows]  # base x, y, z and vx, vy, vz in one gather
        base, blv = base_blv[:3], base_blv[3:]
        yaw = bq[2]
        q = st[sl["arm_q"]]
        if with_ee:
            ee, cy, sy = arm_site_yaw_rows(self.fk, base, yaw, q)
        else:  # after a reset only the observations are needed now; the hook when asked for (_Rows)
            ee, cy, sy = None, np.cos(yaw), np.sin(yaw)
        nb = self._np
        pts = at(nb["target_local"].T)
        goal = at(nb["goal"].T)
        qq = None
        if self.kind == "free":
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
            axis, anchor = at(self._door_np["axis"]), at(self._door_np["anchor"])
            # the handle and the target, rotated about the hinge in one pass
            swung = rotate_about_parts_rows(at(self._door_axis2), np.cos(qd), np.sin(qd), at(self._door_lever),
                                            at(self._door_kxv), at(self._door_kv))
            pos = anchor + swung[:, 0]
            ang = axis * dq
            vel = cross_rows(ang, pos - anchor)
            h = qd / 2  # door orientation: the hinge rotation (axis-angle quaternion) times the q = 0 one
            quat = quat_mul_const_rows(np.cos(h), axis * np.sin(h), at(self._door_quat0_terms))
            tilt = np.zeros(n)
            pw = anchor + swung[:, 1]
            target = np.where(at(nb["target_on_door"])[None], pw, pts)  # casing frame = world
            err = goal - pos
        rows = dict(base=base, yaw=yaw, blv=blv, yaw_rate=bv[2], q=q, dq=st[sl["arm_v"]], pos=pos, quat=quat,
                    vel=vel, ang=ang, tilt=tilt, target=target, err=err, door_q=door_q, qq=qq)
        if ee is not None:
            rows["ee"] = ee
        return rows, (cy, sy)

    def _derived(self, key: str) -> torch.Tensor:
        """Torch view of the derived row ``key`` this step: (N, 3) contiguous for vectors, (N,) for scalars."""
        v = self._cache.get(key)
        if v is None:
            rows = self._rows[key]
            v = torch.from_numpy(np.ascontiguousarray(rows.T) if rows.ndim == 2 else rows)
            self._cache[key] = v
        return v

    base_pos = property(lambda self: self._derived("base"), doc="(N, 3) base x, y, height (world)")
    base_yaw = property(lambda self: self._derived("yaw"))
    base_lin_vel = property(lambda self: self._derived("blv"), doc="(N, 3) base vx, vy, vz (world)")
    base_yaw_rate = property(lambda self: self._derived("yaw_rate"))
    arm_q = property(lambda self: self._derived("q"))
    arm_dq = property(lambda self: self._derived("dq"))
    ee_pos = property(lambda self: self._derived("ee"), doc="(N, 3) hook site ``ee`` (world)")
    obj_pos = property(lambda self: self._derived("pos"), doc="(N, 3) tracked object point (free: body origin; door: handle)")
    obj_quat = property(lambda self: self._derived("quat"))
    obj_vel = property(lambda self: self._derived("vel"))
    obj_ang_vel = property(lambda self: self._derived("ang"))
    obj_tilt = property(lambda self: self._derived("tilt"), doc="(N,) object tilt (deg)")
    target_pos = property(lambda self: self._derived("target"), doc="(N, 3) sampled contact point (world)")
    goal_err = property(lambda self: self._derived("err"), doc="(N, 3) goal - object point (free objects: z = 0)")
    door_angle = property(lambda self: self._derived("door_q"))

    @property
    def contact(self) -> torch.Tensor:
        """(N,) bool: the base touched the object in some substep of this control step."""
        return torch.from_numpy(self._contact_np)

    @property
    def yaw_cs(self) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.from_numpy(self._yaw_cs_np[0]), torch.from_numpy(self._yaw_cs_np[1])

    def _goal_distance(self) -> np.ndarray:
        """(N,) the values of ``goal_err.norm(dim=1)``, once a step (the fused rewards share it)."""
        d = self._cache.get("goal_distance")
        if d is None:
            d = self._cache["goal_distance"] = norm_rows(self._rows["err"])
        return d

    def _ee_target_distance(self) -> np.ndarray:
        """(N,) the values of ``(ee_pos - target_pos).norm(dim=1)``, once a step (reward and log share it)."""
        d = self._cache.get("ee_target_distance")
        if d is None:
            r = self._rows
            d = self._cache["ee_target_distance"] = norm_rows(r["ee"] - r["target"])
        return d

    def joint_limit_fraction(self) -> torch.Tensor:
        """(N,) fraction of the 6 arm joints within 10 % of their range from a position limit."""
        lo, hi = self.arm_range[:, 0], self.arm_range[:, 1]
        margin = 0.1 * (hi - lo)
        near = (self.arm_q < lo + margin) | (self.arm_q > hi - margin)
        return near.to(torch.float64).mean(dim=1)

    def _compute_obs(self) -> TensorDict:
        """The policy and critic groups: the terms of cgx.sim.mdp.observations, fused.

        Equal to concatenating ``observations.POLICY`` (+ ``CRITIC_EXTRA``) term by term (a test
        checks it), computed in numpy rows into one preallocated (53, N) buffer. The 8 world-frame
        vectors are gathered in one (3, 8, N) buffer and turned into the base frame together.
        """
        r, buf, w = self._rows, self._obs_buf, self._world
        c, s = self._yaw_cs_np
        base = r["base"]
        w[:, 0] = r["blv"]
        np.subtract(r["pos"], base, out=w[:, 1])
        quat_axes_rows(r["quat"], w[:, 2], w[:, 3], r["qq"])
        w[:, 4] = r["err"]
        w[:, 5] = r["vel"]
        w[:, 6] = r["ang"]
        np.subtract(r["target"], base, out=w[:, 7])
        bx = c * w[0] + s * w[1]  # (8, N): world -> base frame, x
        by = c * w[1] - s * w[0]
        buf[0:6] = r["q"] - self._arm_q_default_col
        buf[6:12] = r["dq"]
        buf[12:15] = self._gravity_col
        buf[15], buf[16], buf[17] = bx[0], by[0], w[2, 0]
        buf[18] = r["yaw_rate"]
        buf[19] = base[2]
        buf[20:30] = self._np["act"].T
        vec = buf[30:51].reshape(7, 3, -1)  # rows 30..50: 7 vectors x (x, y, z)
        vec[:, 0] = bx[1:]
        vec[:, 1] = by[1:]
        vec[:, 2] = w[2, 1:]
        buf[51] = self._np["obj_mass"]
        buf[52] = self._np["obj_friction"]
        out = torch.from_numpy(buf.T.astype(np.float32))
        return TensorDict({"policy": out[:, :POLICY_OBS_DIM], "critic": out}, batch_size=[self.num_envs])

    def _observe(self, reset_ids: np.ndarray | None, advance: bool) -> TensorDict:
        """This step's observations, with the policy group as a stack of its last ``obs_history`` frames.

        ``advance``: a control step has passed, so every env's frames shift by one (the newest in
        front); ``reset_ids``: these envs start an episode, so all their frames are the new one (no
        frames from the episode before). With ``obs_history`` 1 this is :meth:`_compute_obs`.
        """
        obs = self._compute_obs()
        if self.obs_history == 1:
            return obs
        cur = obs["policy"]
        if self._history is None:  # the first reset: every frame is the current one
            hist = cur[:, None].repeat(1, self.obs_history, 1)
        elif advance:
            hist = torch.cat([cur[:, None], self._history[:, :-1]], dim=1)
        else:
            hist = self._history.clone()
        if reset_ids is not None:
            ids = torch.from_numpy(reset_ids)
            hist[ids] = cur[ids, None]
        self._history = hist
        return TensorDict({"policy": hist.reshape(self.num_envs, -1), "critic": obs["critic"]},
                          batch_size=[self.num_envs])

    def _final_obs(self, ids: np.ndarray) -> dict[str, torch.Tensor]:
        """The observations the envs ``ids`` end their episode on (before this step's reset), for
        learners that bootstrap a truncated episode from its last observation (gymnasium's same-step
        autoreset: ``CgxVectorEnv``'s ``infos["final_obs"]``). Off in training: rsl_rl bootstraps a
        time-out from the value of the step's own observation, so it needs none."""
        obs = self._compute_obs()
        pol = obs["policy"]
        if self.obs_history > 1 and self._history is not None:
            pol = torch.cat([pol[:, None], self._history[:, :-1]], dim=1).reshape(self.num_envs, -1)
        t = torch.from_numpy(ids)
        return {"env_ids": t, "policy": pol[t], "critic": obs["critic"][t]}

    def _compute_obs_terms(self) -> TensorDict:
        """Reference: the observation groups term by term (slow; tests compare it to _compute_obs)."""
        pol = torch.cat([f(self) for f in observations.POLICY], dim=1)
        crit = torch.cat([pol] + [f(self) for f in observations.CRITIC_EXTRA], dim=1)
        return TensorDict({"policy": pol.float(), "critic": crit.float()}, batch_size=[self.num_envs])

    # ------------------------------------------------------------------ episodes and resets
    def _episode_records(self, ids: torch.Tensor) -> dict[str, torch.Tensor]:
        if ids.numel() == 0:  # zero-size tensors: nothing can be written into them, so they are shared
            return dict(self._empty_records)
        idn, r, nb = ids.numpy(), self._rows, self._np
        f32 = lambda x: torch.from_numpy(x.astype(np.float32))  # noqa: E731  (= Tensor.float())
        final = norm_rows(r["err"][:, idn])
        disp = r["pos"][:, idn] - nb["obj_start"][idn].T
        disp = norm_rows(disp[:2] if self.kind == "free" else disp)
        oc = outcomes.classify_np(final, nb["collided"][idn], nb["tipped"][idn], disp, self.spec.success_radius,
                                  self.spec.min_displacement)
        rec = {
            "env_ids": ids.clone(), "outcome": torch.from_numpy(oc), "success": torch.from_numpy(oc == outcomes.SUCCESS),
            "completion_time": f32(nb["first_entry"][idn]), "final_distance": f32(final),
            "displacement": f32(disp), "max_tilt": f32(nb["max_tilt"][idn]),
        }
        if self.spec.joint_limit_fraction:
            steps = np.maximum(self.episode_length_buf.numpy()[idn], 1).astype(np.float64)
            rec["joint_limit_fraction"] = f32(nb["limit_frac_sum"][idn] / steps)
        return rec

    def reset(self) -> tuple[TensorDict, dict]:
        self.reset_with(torch.arange(self.num_envs))
        return self._obs, {}

    def reset_with(self, env_ids: torch.Tensor | None = None, *, goals: torch.Tensor | None = None,
                   robot_pose: torch.Tensor | None = None, object_yaw: torch.Tensor | None = None,
                   arm_q: torch.Tensor | None = None, contact_index: torch.Tensor | None = None,
                   friction: torch.Tensor | None = None, mass: torch.Tensor | None = None) -> TensorDict:
        """Reset ``env_ids`` (default: all), sampling everything not given.

        Overrides, each with one row per reset env (torch or array-like, float64 where real):
        ``goals`` (n, 2) world xy of the goal (free objects; the object starts at the origin),
        ``robot_pose`` (n, 3) base x, y, yaw; ``object_yaw`` (n,); ``arm_q`` (n, 6) arm joints;
        ``contact_index`` (n,) which contact candidate is the exploration target;
        ``friction`` (n,), ``mass`` (n,) object friction coefficient and mass (kg).
        Returns the new observations (all envs). Used by the resets in ``step``, by tests and by the
        qualitative ``goals`` report (fixed poses, goals on a circle).

        Sampling: the env's seeded torch generator, one call for all the uniforms a reset needs (the
        same numbers, in the same order, as the cgx.sim.mdp.events functions draw: the reset is
        identical to sampling with them; tests check), then numpy arithmetic and torch's cos, sin
        and atan2. The writes go through numpy views of the buffers (a torch advanced-index write
        costs ~8 us): a reset step stays cheap.
        """
        return self._reset_with(env_ids, goals=goals, robot_pose=robot_pose, object_yaw=object_yaw, arm_q=arm_q,
                                contact_index=contact_index, friction=friction, mass=mass)

    def _reset_with(self, env_ids: torch.Tensor | None = None, *, goals: Any = None, robot_pose: Any = None,
                    object_yaw: Any = None, arm_q: Any = None, contact_index: Any = None, friction: Any = None,
                    mass: Any = None, rows_current: bool = False) -> TensorDict:
        """:meth:`reset_with`; ``rows_current``: the derived rows hold every env's current state (as
        in ``step``, right after its derived pass), so only the reset envs' columns are recomputed."""
        ids = torch.arange(self.num_envs) if env_ids is None else torch.as_tensor(env_ids, dtype=torch.long).reshape(-1)
        n = ids.numel()
        if n == 0:
            return self._obs
        idn = ids.numpy()
        sp, info, nb = self.spec, self.info, self._np
        f64 = lambda x: torch.as_tensor(x, dtype=torch.float64).detach().cpu().numpy()  # noqa: E731
        free = self.kind == "free"
        pi = math.pi
        # every uniform this reset needs, in the order the cgx.sim.mdp.events functions draw them
        # (object yaw; goal radius, angle; robot distance, bearing, yaw noise; arm; contact point;
        # friction; mass; base mass), from one generator call
        draw_yaw = free and object_yaw is None and sp.random_object_yaw
        u = events.draws(self.gen, {"yaw": n * draw_yaw, "goal": 2 * n * (free and goals is None),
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
                events.uniform_np(-pi, pi, u["yaw"]) if draw_yaw else np.zeros(n))
            angles.append(yaw / 2)
            if goals is None:  # events.goals_in_disk around the origin
                ur, ua = np.split(u["goal"], 2)
                gr = sp.goal_radius * torch.sqrt(torch.from_numpy(ur)).numpy()  # torch's sqrt: not numpy's rounding
                angles.append(2 * pi * ua)
            else:
                gxy = f64(goals).reshape(n, 2)
            clearance = nb["obj_radius"][idn] + sp.robot_clearance
            bearing = (-pi, pi)
            if sp.robot_behind_deg is not None and robot_pose is None:
                # start on the object's far side from the goal: the goal first, then the robot's bearing
                c, s = events.cos_sin(angles)
                angles = []
                if goals is None:
                    gxy = np.stack([0.0 + gr * c[1], 0.0 + gr * s[1]], axis=1)  # centre (0, 0) + ...
                half = math.radians(sp.robot_behind_deg)
                g2 = torch.from_numpy(gxy)  # (n, 2): atan2 of its strided columns, as the events path takes it
                bearing, bearing_centre = (-half, half), (torch.atan2(g2[:, 1], g2[:, 0]) + math.pi).numpy()
        else:
            front = self.door_front.numpy()[idn]
            fa = torch.atan2(torch.from_numpy(np.ascontiguousarray(front[:, 1])), torch.from_numpy(np.ascontiguousarray(front[:, 0])))
            clearance = nb["obj_radius"][idn] + self.door_len.numpy()[idn] + 0.45
            bearing = (0.0, 0.0)  # in front of the door, facing it (rotated by fa below)
        if robot_pose is None:  # events.robot_near_object
            ud, ub, un = np.split(u["robot"], 3)
            dist = clearance + sp.robot_spread * ud
            bear = bearing[0] + (bearing[1] - bearing[0]) * ub
            if bearing_centre is not None:
                bear = bear + bearing_centre
            ryaw = bear + pi + sp.robot_yaw_noise * (2 * un - 1)
            angles += [bear, ryaw]
        if angles:
            c2, s2 = events.cos_sin(angles)
            c, s = (c2, s2) if bearing_centre is None else (c + c2, s + s2)  # lists: [yaw/2, goal angle,] bear, ryaw
        if free:
            ix = self._reset_ix
            st[:, ix["obj_xy_qxy"]] = 0.0
            st[:, ix["obj_qw"]] = c[0]
            st[:, ix["obj_qz"]] = s[0]
            if goals is None and bearing_centre is None:
                gxy = np.stack([0.0 + gr * c[1], 0.0 + gr * s[1]], axis=1)  # centre (0, 0) + ...
            nb["goal"][idn, :2] = gxy
            nb["goal"][idn, 2] = 0.0
        else:
            st[:, self._reset_ix["door_q"]] = 0.0
            nb["goal"][idn] = self.door_goal.numpy()[idn]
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
        b = self._reset_ix["base_xy_yaw"]
        st[:, b[0]], st[:, b[1]], st[:, b[2]] = bx, by, byaw
        if arm_q is not None:
            q = f64(arm_q).reshape(n, 6)
        else:
            q = self._arm_q_default_np + sp.arm_noise * (2 * u["arm"].reshape(n, 6) - 1)
        q = np.maximum(np.minimum(q, self._arm_hi_np), self._arm_lo_np)
        st[:, self._sl["arm_q"]] = q  # the arm's qpos columns (a contiguous run: _state_slices checks)
        # arm actuators are position servos on ctrl; base filter states start at rest
        self.state[idn] = st
        # exploration target and physics randomisation
        if contact_index is not None:
            ti = f64(contact_index).astype(np.int64).reshape(n)
        else:  # events.choose
            k = nb["npoints"][idn]
            ti = np.minimum((u["contact"] * k).astype(np.int64), k - 1)
        nb["target_idx"][idn] = ti
        nb["target_local"][idn] = nb["points"][idn, ti]
        nb["target_on_door"][idn] = nb["point_on_door"][idn, ti]
        if not free:
            dn = self._door_np
            p0 = dn["pos0"][:, idn] + quat_rotate_rows(dn["quat0"][:, idn], nb["target_local"][idn].T)
            self._door_lever[:, 1, idn] = lever = p0 - dn["anchor"][:, idn]
            kxv, kv = rodrigues_parts_rows(dn["axis"][:, idn], lever)
            self._door_kxv[:, 1, idn], self._door_kv[1, idn] = kxv, kv
        fr = f64(friction).reshape(n) if friction is not None else events.uniform_np(*sp.friction_range, u["friction"])
        ms = f64(mass).reshape(n) if mass is not None else events.uniform_np(*sp.mass_range, u["mass"])
        bm = self.base_mass0 + events.uniform_np(-sp.base_mass_delta, sp.base_mass_delta, u["base_mass"])
        self._write_models(idn, fr, ms, bm)
        nb["obj_friction"][idn], nb["obj_mass"][idn] = fr, ms
        # episode buffers
        self.episode_length_buf.numpy()[idn] = 0
        for k in ("act", "prev", "raw", "ep_sums", "max_tilt", "limit_frac_sum"):
            nb[k][idn] = 0.0
        for k in ("collided", "tipped"):
            nb[k][idn] = False
        self._contact_np[idn] = False
        nb["first_entry"][idn] = math.nan
        if n == self.num_envs or not rows_current:
            self._update_derived(with_ee=False)  # the hook position is computed if someone asks for it
        else:  # only the reset envs' state changed since this step's derived pass
            self._update_derived_at(idn)
        r = self._rows
        nb["obj_start"][idn] = r["pos"][:, idn].T
        nb["goal_dist0"][idn] = norm_rows(r["err"][:, idn])
        self._obs = self._observe(idn, advance=rows_current)  # rows_current: a reset inside step
        return self._obs

    def _write_models(self, ids: np.ndarray, friction: np.ndarray, mass: np.ndarray, base_mass: np.ndarray) -> None:
        """Mass and friction randomisation of the reset envs: the values for all of them at once (the
        same IEEE products and quotients as per env), written by the backend
        (``RolloutPhysics.write_object_params``)."""
        s = base_mass / self.base_mass0
        base_m = self.base_mass0 * s  # (n,)
        base_i = self.base_inertia0 * s[:, None]  # (n, 3)
        if self.kind == "free":
            scale = mass / self._obj_mass_sum0_np[ids]
            masses = np.concatenate([self._obj_body_mass0_np[ids] * scale[:, None], base_m[:, None]], axis=1)
            inertias = np.concatenate([self._obj_body_inertia0_np[ids] * scale[:, None, None], base_i[:, None]], axis=1)
        else:
            masses, inertias = base_m[:, None], base_i[:, None]
        self.physics.write_object_params(ids, friction, masses, inertias)

    def _init_model_views(self) -> None:
        """Which model entries the randomisation writes: the mass bodies (the object's and the base)
        and each env's object geoms (a slice where they are contiguous)."""
        info = self.info
        bodies = list(self.mass_bodies) + [info.base_body] if self.kind == "free" else [info.base_body]

        def index(idx):
            idx = [int(i) for i in idx]
            if idx == list(range(idx[0], idx[0] + len(idx))):
                return slice(idx[0], idx[0] + len(idx))
            return np.asarray(idx)

        geoms = [index(i.object_geoms) for i in self._variant_infos]  # variants differ in their parts
        self.physics.bind_object_params(index(bodies), [geoms[v] for v in self.env_variant.tolist()])
        self._obj_mass_sum0_np = np.asarray(self.obj_mass_sum0)
        self._obj_body_mass0_np = np.stack(self.obj_body_mass0)
        self._obj_body_inertia0_np = np.stack(self.obj_body_inertia0)

    # ------------------------------------------------------------------ checkpointing
    # the per-env buffers an episode in progress lives in (numpy views of the torch buffers)
    _EPISODE_BUFFERS = ("raw", "act", "prev", "max_tilt", "first_entry", "collided", "tipped", "goal",
                        "target_idx", "target_local", "target_on_door", "obj_start", "goal_dist0",
                        "obj_mass", "obj_friction", "ep_sums", "limit_frac_sum")

    def state_dict(self) -> dict[str, Any]:
        """Everything that changes while the env runs, as copies: the physics state, the episode
        buffers and counters, the per-env randomised model values, the sampling generator, the
        current observations and group weights.

        Why: a training run that resumes from a checkpoint continues the same episodes, so it gives
        the same numbers as one that was never interrupted (``cgx.experiments.train`` saves this
        with every checkpoint). :meth:`load_state_dict` restores it on an env built with the same
        task, objects, number of envs and seed.
        """
        nb = self._np
        d: dict[str, Any] = {
            "num_envs": self.num_envs, "nstate": self.nstate, "task": self.spec.name,
            "state": self.state.copy(), "episode_length": self.episode_length_buf.numpy().copy(),
            "contact": self._contact_np.copy(), "buffers": {k: nb[k].copy() for k in self._EPISODE_BUFFERS},
            **self.physics.object_params(),
            "generator": self.gen.get_state(), "group_weights": self.group_weights.clone(),
            "physics_resets_total": self.physics_resets_total,
            "yaw_cs": tuple(x.copy() for x in self._yaw_cs_np),
            "obs": {k: v.clone() for k, v in self._obs.items()},
        }
        if self.kind == "door":
            d["door"] = {"lever": self._door_lever.copy(), "kxv": self._door_kxv.copy(), "kv": self._door_kv.copy()}
        return d

    def load_state_dict(self, d: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` in place (the buffers keep their identity: views stay valid)."""
        for key, mine in (("task", self.spec.name), ("num_envs", self.num_envs), ("nstate", self.nstate)):
            if d.get(key) != mine:
                raise ValueError(f"env state for {key} = {d.get(key)!r}, this env has {mine!r}")
        frames = d["obs"]["policy"].shape[1] // POLICY_OBS_DIM  # checked before anything is written
        if frames != self.obs_history:
            raise ValueError(f"env state for obs_history = {frames}, this env has {self.obs_history}")
        nb = self._np
        self.state[:] = d["state"]
        self.episode_length_buf.numpy()[:] = d["episode_length"]
        self._contact_np[:] = d["contact"]
        for k in self._EPISODE_BUFFERS:
            nb[k][:] = d["buffers"][k]
        self.physics.load_object_params(d)
        self.gen.set_state(d["generator"])
        self.group_weights = d["group_weights"].clone()
        self.physics_resets_total = int(d["physics_resets_total"])
        if self.kind == "door":
            self._door_lever[:], self._door_kxv[:], self._door_kv[:] = d["door"]["lever"], d["door"]["kxv"], d["door"]["kv"]
        self._update_derived()
        # as the last step left them (a reset env's rows there came from the partial derived pass)
        self._yaw_cs_np = tuple(x.copy() for x in d["yaw_cs"])
        self._obs = TensorDict({k: v.clone() for k, v in d["obs"].items()}, batch_size=[self.num_envs])
        if self.obs_history > 1:
            self._history = self._obs["policy"].reshape(self.num_envs, self.obs_history, -1).clone()

    # ------------------------------------------------------------------ benchmarking
    def raw_rollout_seconds(self, steps: int) -> float:
        """Seconds for ``steps`` control steps of bare ``mujoco.rollout`` on the same models/buffers."""
        state = self.state.copy()
        t = time.perf_counter()
        for _ in range(steps):
            self._physics()
            self.state[:] = self.state_out[:, -1]
        dt = time.perf_counter() - t
        self.state[:] = state
        return dt

    def raw_replay_seconds(self, inputs: list[tuple[np.ndarray, np.ndarray]]) -> float:
        """Seconds of bare ``mujoco.rollout`` for recorded control steps: each (state before the
        step, its controls) is loaded untimed, then one physics call + the state copy-back is timed,
        as in :meth:`step`. The env's state and controls are restored afterwards."""
        keep = self.state.copy(), self.ctrl.copy()
        dt = 0.0
        for state0, ctrl in inputs:
            self.state[:] = state0
            self.ctrl[:] = ctrl
            t = time.perf_counter()
            self._physics()
            self.state[:] = self.state_out[:, -1]
            dt += time.perf_counter() - t
        self.state[:], self.ctrl[:] = keep
        return dt

    def close(self) -> None:
        self.physics.close()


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


def _state_slices(info: S.SceneInfo) -> dict[str, Any]:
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
