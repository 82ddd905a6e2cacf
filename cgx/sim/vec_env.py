"""The vectorised MuJoCo env: an rsl_rl ``VecEnv`` over N envs with reward groups and outcomes.

How a control step runs (``step``), and why it is fast on a CPU:

1. The 10-D action is clipped and scaled to actuator controls (:func:`cgx.sim.robot.scale_actions`),
   written into a preallocated control buffer, the same control for the 4 substeps.
2. One ``mujoco.rollout`` call per *structure group* steps those envs 4 physics substeps on a
   reused thread pool (``Rollout(nthread=...)``, GIL released), reading initial states from and
   writing states and sensor data into preallocated numpy buffers -- contiguous row slices, no
   copies. Envs are laid out so every group of structurally identical models is one contiguous
   slice (models in one rollout call must be structurally identical; MuJoCo does not check).
3. Everything else -- kinematics, observations, rewards, terminations, outcomes, resets -- is
   batched torch over all envs, on views of the same buffers.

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

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import mujoco
import numpy as np
import torch
from mujoco import rollout as mj_rollout
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from cgx.sim import robot as R
from cgx.sim import scene as S
from cgx.sim.kinematics import (ArmFK, arm_site_rows, axis_angle_quat_rows, cross_rows, quat_axes_rows, quat_mul_rows,
                                quat_rotate, quat_rotate_rows, rotate_about, rotate_about_rows, tilt_deg_rows)
from cgx.sim.mdp import events, observations, outcomes, terminations
from cgx.sim.tasks import GROUP_NAMES, OUTCOMES

DEFAULT_GROUP_WEIGHTS = (0.75, 0.1, 0.15)  # the paper's initial weights (cgx.rl schedules them)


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
                 episode_length_s: float | None = None):
        if not objects:
            raise ValueError("no objects")
        self.spec, self.params, self.objects = spec, params, objects
        self.num_envs, self.num_actions = int(num_envs), R.NUM_ACTIONS
        self.device = str(device)
        self.cfg = {"task": spec.name, "objects": [o.name for o in objects]}
        self.dt = S.CONTROL_DT
        self.episode_length_s = float(episode_length_s or spec.episode_length_s)
        self.max_episode_length = int(round(self.episode_length_s / self.dt))
        self.gen = torch.Generator().manual_seed(int(seed))
        N = self.num_envs

        # --- compile one model per object variant; lay envs out by (structure group, variant) ---
        base_models = [S.compile_scene(o.xml_path, params) for o in objects]
        infos = [S.scene_info(m) for m in base_models]
        kinds = {i.kind for i in infos}
        if len(kinds) != 1 or len({i.nstate for i in infos}) != 1:
            raise ValueError("all objects of a task must share the joint layout (free or door)")
        self.info = info = infos[0]
        self.kind = info.kind
        counts = np.full(len(objects), N // len(objects))
        extra = torch.randperm(len(objects), generator=self.gen)[: N % len(objects)].numpy()
        counts[extra] += 1
        sigs = sorted({i.signature for i in infos}, key=repr)
        order = sorted(range(len(objects)), key=lambda v: (sigs.index(infos[v].signature), v))
        self.env_variant = torch.tensor(np.repeat(order, counts[order]), dtype=torch.long)
        self.models = [copy.deepcopy(base_models[v]) for v in self.env_variant.tolist()]
        self.groups: list[tuple[int, int, list, list]] = []
        nthread = max(1, int(sim_threads))
        start = 0
        for sig in sigs:
            n = int(sum(counts[v] for v in range(len(objects)) if infos[v].signature == sig))
            if n == 0:
                continue
            models = self.models[start:start + n]
            datas = [mujoco.MjData(models[0]) for _ in range(nthread)]
            self.groups.append((start, start + n, models, datas))
            start += n
        self.rollout = mj_rollout.Rollout(nthread=nthread if nthread > 1 else 0)
        self.nthread = nthread

        # --- preallocated buffers (numpy, float64) and torch views of them ---
        self.nstate, self.nu, self.nsens = info.nstate, base_models[0].nu, base_models[0].nsensordata
        self.state = np.zeros((N, self.nstate))
        self.ctrl = np.zeros((N, S.SUBSTEPS, self.nu))
        self.state_out = np.zeros((N, S.SUBSTEPS, self.nstate))
        self.sens_out = np.zeros((N, S.SUBSTEPS, self.nsens))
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
        self.contact = torch.zeros(N, dtype=torch.bool)
        self.max_tilt = torch.zeros(N, **f64)
        self.collided = torch.zeros(N, dtype=torch.bool)
        self.tipped = torch.zeros(N, dtype=torch.bool)
        self.first_entry = torch.full((N,), math.nan, **f64)
        self.limit_frac_sum = torch.zeros(N, **f64)
        self.term_names = [t.name for t in spec.rewards]
        self.term_groups = torch.tensor([GROUP_NAMES.index(t.group) for t in spec.rewards])
        self.term_weights = torch.tensor([t.weight for t in spec.rewards], **f64)
        self.ep_sums = torch.zeros(N, len(spec.rewards), **f64)
        self._term_onehot = torch.nn.functional.one_hot(self.term_groups, 3).to(torch.float64)
        self._term_scale = self.term_weights * self.dt
        self._np = {"raw": self.raw_actions.numpy(), "act": self.actions.numpy(), "prev": self.prev_actions.numpy(),
                    "max_tilt": self.max_tilt.numpy(), "first_entry": self.first_entry.numpy(),
                    "collided": self.collided.numpy(), "tipped": self.tipped.numpy()}
        self.group_weights = torch.tensor(DEFAULT_GROUP_WEIGHTS, dtype=torch.float32)
        self.physics_resets_total = 0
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
        np.clip(nb["raw"], -1.0, 1.0, out=nb["act"])
        c, s = self._yaw_cs_np
        self.ctrl[:] = R.scale_actions_np(nb["act"], c, s, self._scale_consts_np)[:, None, :]
        t0 = self.state[:, 0].copy()
        self._physics()
        self.state[:] = self.state_out[:, -1]
        contact = self.sens_out[:, :, self.info.contact_adr].max(axis=1) > 0.5
        bad_np = self._diverged(t0)
        any_bad = bool(bad_np.any())
        if any_bad:
            self.state[bad_np] = self.default_states.numpy()[bad_np]
            contact[bad_np] = False
        bad = torch.from_numpy(bad_np)
        self.contact = torch.from_numpy(contact)
        self.episode_length_buf += 1
        self._update_derived()

        # rewards: term x weight x dt, summed per group
        terms = torch.stack([t.func(self, **t.params) for t in self.spec.rewards], dim=1)
        if any_bad:
            terms[bad] = 0.0
        scaled = terms * self._term_scale
        self.ep_sums += scaled
        groups = scaled @ self._term_onehot  # (N, T) @ (T, 3)

        # episode statistics and terminations (numpy views of the torch buffers)
        tilt = self.obj_tilt.numpy()
        np.maximum(nb["max_tilt"], tilt, out=nb["max_tilt"])
        err = self._rows["err"]
        inside = (err * err).sum(axis=0) < self.spec.success_radius ** 2
        fe = nb["first_entry"]
        newly = inside & np.isnan(fe)
        if newly.any():
            fe[newly] = self.episode_length_buf.numpy()[newly] * self.dt
        if self.spec.joint_limit_fraction:
            self.limit_frac_sum += self.joint_limit_fraction()
        # the termination terms (torch, cgx.sim.mdp.terminations), combined in numpy views
        contact = terminations.base_object_contact(self).numpy()
        tipover = terminations.object_tipped(self, self.spec.max_tilt_deg).numpy() if self.kind == "free" else np.zeros_like(contact)
        nb["collided"] |= contact
        nb["tipped"] |= tipover
        terminated = (contact | tipover) if self.spec.terminate_on_tipover else contact.copy()
        terminated &= ~bad_np
        time_outs_np = terminations.truncated(terminations.time_out(self).numpy(), terminated, bad_np)
        dones_np = terminated | time_outs_np
        dones, time_outs = torch.from_numpy(dones_np), torch.from_numpy(time_outs_np)

        extras: dict[str, Any] = {"reward_groups": groups.float(), "time_outs": time_outs}
        nbad = int(bad_np.sum()) if any_bad else 0
        log: dict[str, float] = {"Physics/resets": float(nbad)}
        # per-step mean hook-to-contact-target distance: whether exploration brings the hook to the object
        log["Metrics/ee_target_distance"] = float((self.ee_pos - self.target_pos).norm(dim=1).mean())
        self.physics_resets_total += nbad
        finished = torch.from_numpy(np.flatnonzero(dones_np & ~bad_np))
        extras["episodes"] = self._episode_records(finished)
        if finished.numel():
            for i, name in enumerate(self.term_names):
                log[f"Episode_Reward/{name}"] = float(self.ep_sums[finished, i].mean())
            for g, gname in enumerate(GROUP_NAMES):
                sel = self.term_groups == g
                log[f"Episode_Group/{gname}"] = float(self.ep_sums[finished][:, sel].sum(1).mean())
            oc = extras["episodes"]["outcome"]
            for k, name in enumerate(OUTCOMES):
                log[f"Episode_Outcome/{name}"] = float((oc == k).float().mean())
        extras["log"] = log
        reset_ids = torch.from_numpy(np.flatnonzero(dones_np))
        if reset_ids.numel():
            self.reset_with(reset_ids)
        else:
            self._obs = self._compute_obs()
        rew = groups.float() @ self.group_weights
        if self.device != "cpu":  # the physics and the bookkeeping stay on the CPU
            extras["reward_groups"], extras["time_outs"] = extras["reward_groups"].to(self.device), extras["time_outs"].to(self.device)
            return self._obs.to(self.device), rew.to(self.device), dones.long().to(self.device), extras
        return self._obs, rew, dones.long(), extras

    # ------------------------------------------------------------------ physics
    def _physics(self) -> None:
        for s, e, models, datas in self.groups:
            self.rollout.rollout(models, datas, self.state[s:e], self.ctrl[s:e], control_spec=mujoco.mjtState.mjSTATE_CTRL.value,
                                 skip_checks=True, nstep=S.SUBSTEPS, initial_warmstart=None,
                                 state=self.state_out[s:e], sensordata=self.sens_out[s:e], chunk_size=None)

    def _diverged(self, t0: np.ndarray) -> np.ndarray:
        """NaN/inf state, MuJoCo's internal instability reset (time jumps back), or exploding velocity."""
        st = self.state
        finite = np.isfinite(st.sum(axis=1))  # a NaN/inf anywhere poisons the sum
        reset_inside = np.abs(st[:, 0] - (t0 + S.CONTROL_DT)) > 0.5 * S.PHYSICS_DT
        with np.errstate(invalid="ignore"):
            exploding = ~(np.abs(st[:, self._qvel_slice]).max(axis=1) < 100.0)
        return ~finite | reset_inside | exploding

    # ------------------------------------------------------------------ derived state
    def _update_derived(self) -> None:
        """Kinematic quantities every term reads, from the state buffer.

        Computed in numpy "rows" layout (cgx.sim.kinematics ``*_rows``: every component one
        contiguous row) and exposed as torch views (N, 3) without copies: at N = 256 a numpy op costs
        ~0.4 us, a torch op ~1-2.5 us, a torch advanced index ~8 us and a batched 3x3 matmul ~14 us.
        """
        sl = self._sl
        st = np.ascontiguousarray(self.state.T)  # (nstate, N)
        t = lambda rows: torch.from_numpy(np.ascontiguousarray(rows.T))  # noqa: E731  (3, N) -> (N, 3)
        bq, bv = st[sl["base_q"]], st[sl["base_v"]]
        base = bq[[0, 1, 3]]
        yaw = bq[2]
        self._yaw_cs_np = (np.cos(yaw), np.sin(yaw))
        self.base_pos, self.base_yaw = t(base), torch.from_numpy(yaw)
        self.yaw_cs = (torch.from_numpy(self._yaw_cs_np[0]), torch.from_numpy(self._yaw_cs_np[1]))
        blv = bv[[0, 1, 3]]
        self.base_lin_vel, self.base_yaw_rate = t(blv), torch.from_numpy(bv[2])
        q = st[sl["arm_q"]]
        self.arm_q, self.arm_dq = t(q), t(st[sl["arm_v"]])
        ee = arm_site_rows(self.fk, base, yaw, q)
        self.ee_pos = t(ee)
        pts = self.target_local.numpy().T
        goal = self.goal.numpy().T
        if self.kind == "free":
            pos, quat = st[sl["obj_pos"]], st[sl["obj_quat"]]
            vel = st[sl["obj_linvel"]]
            ang = quat_rotate_rows(quat, st[sl["obj_angvel"]])
            tilt = tilt_deg_rows(quat)
            target = pos + quat_rotate_rows(quat, pts)
            err = goal - pos
            err[2] = 0.0
        else:
            qd, dq = st[sl["door_q"]], st[sl["door_v"]]
            self.door_angle = torch.from_numpy(qd)
            axis, anchor = self._door_np["axis"], self._door_np["anchor"]
            pos = anchor + rotate_about_rows(axis, qd, self._door_np["handle0"] - anchor)
            ang = axis * dq
            vel = cross_rows(ang, pos - anchor)
            quat = quat_mul_rows(axis_angle_quat_rows(axis, qd), self._door_np["quat0"])
            tilt = np.zeros(self.num_envs)
            p0 = self._door_np["pos0"] + quat_rotate_rows(self._door_np["quat0"], pts)
            pw = anchor + rotate_about_rows(axis, qd, p0 - anchor)
            target = np.where(self.target_on_door.numpy()[None], pw, pts)  # casing frame = world
            err = goal - pos
        self._rows = {"base": base, "blv": blv, "pos": pos, "quat": quat, "vel": vel, "ang": ang, "target": target, "err": err}
        self.obj_pos, self.obj_quat, self.obj_vel, self.obj_ang_vel = t(pos), t(quat), t(vel), t(ang)
        self.obj_tilt = torch.from_numpy(tilt)
        self.target_pos, self.goal_err = t(target), t(err)

    def joint_limit_fraction(self) -> torch.Tensor:
        """(N,) fraction of the 6 arm joints within 10 % of their range from a position limit."""
        lo, hi = self.arm_range[:, 0], self.arm_range[:, 1]
        margin = 0.1 * (hi - lo)
        near = (self.arm_q < lo + margin) | (self.arm_q > hi - margin)
        return near.to(torch.float64).mean(dim=1)

    def _compute_obs(self) -> TensorDict:
        """The policy and critic groups: the terms of cgx.sim.mdp.observations, fused.

        Equal to concatenating ``observations.POLICY`` (+ ``CRITIC_EXTRA``) term by term (a test
        checks it), computed in numpy rows into one preallocated (53, N) buffer.
        """
        r, buf = self._rows, self._obs_buf
        c, s = self._yaw_cs_np
        c0, c1 = quat_axes_rows(r["quat"])

        def to_base(v, at):  # world (3, N) -> base frame, written at rows at..at+3
            buf[at] = c * v[0] + s * v[1]
            buf[at + 1] = c * v[1] - s * v[0]
            buf[at + 2] = v[2]

        buf[0:6] = self.arm_q.numpy().T - self._arm_q_default_col
        buf[6:12] = self.arm_dq.numpy().T
        buf[12:15] = self._gravity_col
        to_base(r["blv"], 15)
        buf[18] = self.base_yaw_rate.numpy()
        buf[19] = r["base"][2]
        buf[20:30] = self.actions.numpy().T
        to_base(r["pos"] - r["base"], 30)
        to_base(c0, 33)
        to_base(c1, 36)
        to_base(r["err"], 39)
        to_base(r["vel"], 42)
        to_base(r["ang"], 45)
        to_base(r["target"] - r["base"], 48)
        buf[51] = self.obj_mass.numpy()
        buf[52] = self.obj_friction.numpy()
        out = torch.from_numpy(buf.T.astype(np.float32))
        return TensorDict({"policy": out[:, :42], "critic": out}, batch_size=[self.num_envs])

    def _compute_obs_terms(self) -> TensorDict:
        """Reference: the observation groups term by term (slow; tests compare it to _compute_obs)."""
        pol = torch.cat([f(self) for f in observations.POLICY], dim=1)
        crit = torch.cat([pol] + [f(self) for f in observations.CRITIC_EXTRA], dim=1)
        return TensorDict({"policy": pol.float(), "critic": crit.float()}, batch_size=[self.num_envs])

    # ------------------------------------------------------------------ episodes and resets
    def _episode_records(self, ids: torch.Tensor) -> dict[str, torch.Tensor]:
        if ids.numel() == 0:
            return {k: v.clone() for k, v in self._empty_records.items()}
        final = self.goal_err[ids].norm(dim=1)
        disp = (self.obj_pos[ids] - self.obj_start[ids])
        if self.kind == "free":
            disp = disp[:, :2]
        disp = disp.norm(dim=1)
        oc = outcomes.classify(final, self.collided[ids], self.tipped[ids], disp, self.spec.success_radius, self.spec.min_displacement)
        rec = {
            "env_ids": ids.clone(), "outcome": oc, "success": oc == outcomes.SUCCESS,
            "completion_time": self.first_entry[ids].float(), "final_distance": final.float(),
            "displacement": disp.float(), "max_tilt": self.max_tilt[ids].float(),
        }
        if self.spec.joint_limit_fraction:
            steps = self.episode_length_buf[ids].clamp_min(1).to(torch.float64)
            rec["joint_limit_fraction"] = (self.limit_frac_sum[ids] / steps).float()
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
        """
        ids = torch.arange(self.num_envs) if env_ids is None else torch.as_tensor(env_ids, dtype=torch.long).reshape(-1)
        n = ids.numel()
        if n == 0:
            return self._obs
        g, sp, info = self.gen, self.spec, self.info
        as64 = lambda x: torch.as_tensor(x, dtype=torch.float64)  # noqa: E731
        st = self.default_states[ids].clone()
        qp0 = info.s_qpos
        # object
        if self.kind == "free":
            yaw = as64(object_yaw) if object_yaw is not None else (
                events.uniform(-math.pi, math.pi, n, g) if sp.random_object_yaw else torch.zeros(n, dtype=torch.float64))
            oq = qp0 + info.obj_qpos
            st[:, oq[0]] = 0.0
            st[:, oq[1]] = 0.0
            st[:, oq[3]] = torch.cos(yaw / 2)
            st[:, oq[4]] = 0.0
            st[:, oq[5]] = 0.0
            st[:, oq[6]] = torch.sin(yaw / 2)
            centre = torch.zeros(n, 2, dtype=torch.float64)
            gxy = as64(goals).reshape(n, 2) if goals is not None else events.goals_in_disk(centre, sp.goal_radius, g)
            self.goal[ids, :2] = gxy
            self.goal[ids, 2] = 0.0
            bearing, bearing_centre = (-math.pi, math.pi), None
            if sp.robot_behind_deg is not None:  # start on the object's far side from the goal
                half = math.radians(sp.robot_behind_deg)
                bearing, bearing_centre = (-half, half), torch.atan2(gxy[:, 1], gxy[:, 0]) + math.pi
            clearance = self.obj_radius[ids] + sp.robot_clearance
        else:
            st[:, qp0 + info.obj_qpos[0]] = 0.0
            self.goal[ids] = self.door_goal[ids]
            fa = torch.atan2(self.door_front[ids, 1], self.door_front[ids, 0])
            bearing = None
            clearance = self.obj_radius[ids] + self.door_len[ids] + 0.45
        # robot
        if robot_pose is not None:
            rp = as64(robot_pose).reshape(n, 3)
            bx, by, byaw = rp[:, 0], rp[:, 1], rp[:, 2]
        elif bearing is None:  # dishwasher: in front of the door, facing it
            bx, by, byaw = events.robot_near_object(n, clearance, g, sp.robot_spread, sp.robot_yaw_noise, (0.0, 0.0))
            rot = torch.stack([torch.cos(fa), torch.sin(fa)], dim=1)
            x, y = bx * rot[:, 0] - by * rot[:, 1], bx * rot[:, 1] + by * rot[:, 0]
            bx, by, byaw = x, y, torch.atan2(torch.sin(byaw + fa), torch.cos(byaw + fa))
        else:
            bx, by, byaw = events.robot_near_object(n, clearance, g, sp.robot_spread, sp.robot_yaw_noise, bearing,
                                                    bearing_centre)
        b = qp0 + info.base_qpos
        st[:, b[0]], st[:, b[1]], st[:, b[2]] = bx, by, byaw
        if arm_q is not None:
            q = as64(arm_q).reshape(n, 6)
        else:
            q = self.arm_q_default + sp.arm_noise * (2 * torch.rand(n, 6, generator=g, dtype=torch.float64) - 1)
        q = torch.maximum(torch.minimum(q, self.arm_range[:, 1]), self.arm_range[:, 0])
        st[:, qp0 + info.arm_qpos] = q
        # arm actuators are position servos on ctrl; base filter states start at rest
        self.state_t[ids] = st
        # exploration target and physics randomisation
        self.target_idx[ids] = as64(contact_index).long() if contact_index is not None else events.choose(self.npoints[ids], g)
        self.target_local[ids] = self.points[ids, self.target_idx[ids]]
        self.target_on_door[ids] = self.point_on_door[ids, self.target_idx[ids]]
        fr = as64(friction) if friction is not None else events.uniform(*sp.friction_range, n, g)
        ms = as64(mass) if mass is not None else events.uniform(*sp.mass_range, n, g)
        bm = self.base_mass0 + events.uniform(-sp.base_mass_delta, sp.base_mass_delta, n, g)
        self._write_models(ids, fr, ms, bm)
        self.obj_friction[ids], self.obj_mass[ids] = fr, ms
        # episode buffers
        self.episode_length_buf[ids] = 0
        self.actions[ids] = 0.0
        self.prev_actions[ids] = 0.0
        self.raw_actions[ids] = 0.0
        self.ep_sums[ids] = 0.0
        self.max_tilt[ids] = 0.0
        self.collided[ids] = False
        self.tipped[ids] = False
        self.contact[ids] = False
        self.first_entry[ids] = math.nan
        self.limit_frac_sum[ids] = 0.0
        self._update_derived()
        self.obj_start[ids] = self.obj_pos[ids]
        self.goal_dist0[ids] = self.goal_err[ids].norm(dim=1)
        self._obs = self._compute_obs()
        return self._obs

    def _write_models(self, ids: torch.Tensor, friction: torch.Tensor, mass: torch.Tensor, base_mass: torch.Tensor) -> None:
        """Mass and friction randomisation on the reset envs' own model copies.

        The one per-env loop outside MuJoCo: each env's MjModel is a separate C struct, so the writes
        cannot be batched. It runs once per *reset* env (3 small array writes), not per step.
        """
        info = self.info
        mb, geoms = self.mass_bodies, info.object_geoms
        for j, i in enumerate(ids.tolist()):
            m = self.models[i]
            m.geom_friction[geoms, 0] = float(friction[j])
            if self.kind == "free":
                m0, I0 = self.obj_body_mass0[i], self.obj_body_inertia0[i]
                scale = float(mass[j]) / max(float(m0.sum()), 1e-9)
                m.body_mass[mb] = m0 * scale
                m.body_inertia[mb] = I0 * scale
            s = float(base_mass[j]) / self.base_mass0
            m.body_mass[info.base_body] = self.base_mass0 * s
            m.body_inertia[info.base_body] = self.base_inertia0 * s

    # ------------------------------------------------------------------ benchmarking
    def raw_rollout_seconds(self, steps: int) -> float:
        """Seconds for ``steps`` control steps of bare ``mujoco.rollout`` on the same models/buffers."""
        import time

        state = self.state.copy()
        t = time.perf_counter()
        for _ in range(steps):
            self._physics()
            self.state[:] = self.state_out[:, -1]
        dt = time.perf_counter() - t
        self.state[:] = state
        return dt

    def close(self) -> None:
        if self.rollout is not None:
            self.rollout.close()
            self.rollout = None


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
