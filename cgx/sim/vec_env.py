"""The vectorised MuJoCo env: an rsl_rl ``VecEnv`` over N envs with reward groups and outcomes.

How a control step runs (``step``), and why it is fast on a CPU:

1. The 10-D action is clipped and scaled to actuator controls (:func:`cgx.sim.robot.scale_actions`),
   written into a preallocated control buffer, the same control for every substep (4 by default;
   the task option ``substeps``).
2. The physics backend (``cgx.sim.physics``: ``rollout``, or ``warp`` on MuJoCo Warp) steps every
   env through the substeps. Backend
   ``rollout``: one ``mujoco.rollout`` call per *structure group* on a reused thread pool, reading
   and writing preallocated numpy buffers (the env's ``state``, ``ctrl``, ``state_out``,
   ``sens_out`` are the backend's). Envs are laid out here so every group of structurally identical
   models is one contiguous slice (models in one rollout call must be structurally identical).
3. Everything else -- kinematics, observations, rewards, terminations, outcomes, resets -- is
   batched over all envs in numpy "rows" (each state component one contiguous row of N values),
   on views of the same buffers: at N = 256 an op costs ~0.4 us in numpy against ~1-3 us in torch,
   and the step makes a few hundred, so this is most of what the env adds to the physics. Torch
   runs where numpy would round differently (tanh, exp, sqrt, cos/sin, sums of more than 3 terms),
   so the values are the torch functions' the stored runs were trained on. The reward terms read
   the rows through ``env.ops`` (cgx.sim.mdp.ops) and run on torch tensors unchanged; the torch
   (N, 3) attributes (``goal_err``, ``ee_pos``, ...), for terms of one's own, are built from the
   rows on first access.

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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from cgx.contracts import GROUP_NAMES, INITIAL_WEIGHTS, OUTCOMES
from cgx.sim import robot as R
from cgx.sim import scene as S
from cgx.sim.kinematics import rotate_about
from cgx.sim.managers import checkpoint, derived, episodes, layout, observe, resets
from cgx.sim.managers.rewards import RewardEvaluator
from cgx.sim.managers.observe import POLICY_OBS_DIM
from cgx.sim.mdp.ops import NUMPY
from cgx.sim.tasks.spec import RewardTerm, TaskSpec

__all__ = ["CgxVecEnv", "ObjectVariant", "POLICY_OBS_DIM", "RewardTerm", "TaskSpec"]

DEFAULT_GROUP_WEIGHTS = tuple(INITIAL_WEIGHTS[g] for g in GROUP_NAMES)  # until the learner sets its schedule's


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
    outcomes = OUTCOMES  # the names extras["episodes"]["outcome"] indexes (cgx.sim.mdp.outcomes classifies)

    def __init__(self, spec: TaskSpec, objects: list[ObjectVariant], num_envs: int, seed: int = 0,
                 device: str = "cpu", sim_threads: int = 1, params: R.RobotParams = R.DEFAULT_PARAMS,
                 episode_length_s: float | None = None, obs_history: int = 1, backend: str = "rollout"):
        if not objects:
            raise ValueError("no objects")
        self.spec, self.params, self.objects = spec, params, objects
        self.num_envs, self.num_actions = int(num_envs), R.NUM_ACTIONS
        self.device = str(device)
        self.cfg = {"task": spec.name, "objects": [o.name for o in objects]}
        self.dt = S.CONTROL_DT
        self.substeps = int(spec.sim["substeps"])
        if self.substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {self.substeps}")
        self.physics_dt = S.CONTROL_DT / self.substeps
        self.episode_length_s = float(episode_length_s or spec.sim["episode_length_s"])
        # what the step reads of the task's terminations and outcome rules (the events are read at
        # each reset, from the spec)
        self.reward_terms = spec.active_rewards
        self.terminate_on_contact = bool(spec.terminations["base_contact"].enabled)
        self.terminate_on_tipover = bool(spec.terminations["object_tipped"].enabled)
        self.max_tilt_deg = float(spec.terminations["object_tipped"].params["max_tilt_deg"])
        self.success_radius = float(spec.outcome_rules["success_radius"])
        self.min_displacement = float(spec.outcome_rules["min_displacement"])
        self.record_joint_limits = bool(spec.outcome_rules["joint_limit_fraction"])
        self.obs_groups = {"policy": spec.observation_group("policy"), "critic": spec.observation_group("critic")}
        self._obs_layout: observe.Layout | None = None  # made at the first observation (cgx.sim.managers.observe)
        self.max_episode_length = int(round(self.episode_length_s / self.dt))
        self.gen = torch.Generator().manual_seed(int(seed))
        N = self.num_envs

        base_models = layout.build(self, objects, params, sim_threads, backend)  # the backend and the env layout
        info = self.info
        # --- the backend's buffers (numpy, float64), and torch views of them ---
        self.nstate, self.nu, self.nsens = info.nstate, base_models[0].nu, base_models[0].nsensordata
        if self.physics.nstate != self.nstate:
            raise ValueError(f"physics state size {self.physics.nstate} != the scene's {self.nstate}")
        ph = self.physics
        self.state, self.ctrl, self.state_out, self.sens_out = ph.state, ph.ctrl, ph.state_out, ph.sens_out
        self.state_t = torch.from_numpy(self.state)
        self.ctrl_t = torch.from_numpy(self.ctrl)
        self.default_states = torch.from_numpy(np.stack([S.default_state(base_models[v], params) for v in self.env_variant.tolist()]))

        layout.constants(self, objects, params, base_models)  # kinematics and per-env constants
        resets.init_model_constants(self, base_models)
        if self.kind == "door":
            derived.init_door(self, base_models)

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
        self.near_limit_steps = torch.zeros(N, **f64)  # steps with an arm joint near a limit (dishwasher)
        self.door_max = torch.zeros(N, **f64)  # the largest door angle of the episode (rad)
        self.term_names = [t.name for t in self.reward_terms]
        self.term_groups = torch.tensor([GROUP_NAMES.index(t.group) for t in self.reward_terms], dtype=torch.long)
        self.term_weights = torch.tensor([t.weight for t in self.reward_terms], **f64)
        self.ep_sums = torch.zeros(N, len(self.reward_terms), **f64)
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
                    "limit_frac_sum": self.limit_frac_sum.numpy(),
                    "near_limit_steps": self.near_limit_steps.numpy(), "door_max": self.door_max.numpy(), "default_states": self.default_states.numpy(),
                    "points": self.points.numpy(), "npoints": self.npoints.numpy(),
                    "point_on_door": self.point_on_door.numpy(), "obj_radius": self.obj_radius.numpy()}
        self._group_index = [torch.nonzero(self.term_groups == g).reshape(-1) for g in range(len(GROUP_NAMES))]
        margin = 0.1 * (self.arm_range[:, 1] - self.arm_range[:, 0])  # joint_limit_fraction's bounds, as rows
        self._near_lo = (self.arm_range[:, 0] + margin).numpy()[:, None]
        self._near_hi = (self.arm_range[:, 1] - margin).numpy()[:, None]
        self._group_members = [np.flatnonzero(self.term_groups.numpy() == g).tolist() for g in range(len(GROUP_NAMES))]
        self._term_scale_col = self._term_scale.numpy()[:, None]
        self._rewards = RewardEvaluator()
        self.ops = NUMPY  # the array operations the terms use on this env's rows (cgx.sim.mdp.ops)
        self._cache: dict[str, Any] = {}
        self._rows: dict[str, np.ndarray] = {}
        self.group_weights = torch.tensor(DEFAULT_GROUP_WEIGHTS, dtype=torch.float32)
        self.physics_resets_total = 0
        self.keep_final_obs = False  # step's extras["final_obs"] (see _final_obs)
        self.obs_history = max(1, int(obs_history or 1))
        self._history: torch.Tensor | None = None  # (N, obs_history, policy_obs_dim) policy frames, newest first
        self.reset_with(torch.arange(N))
        self.policy_obs_dim = int(self._compute_obs()["policy"].shape[1])  # one frame
        self._empty_records = {k: v[:0].clone() for k, v in self._episode_records(torch.arange(1)).items()}

    # ------------------------------------------------------------------ construction helpers

    def _door_point(self, x0: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        """World point ``x0`` (given at q = 0) rotated with the door to angle q (per env)."""
        return self.door_anchor + rotate_about(self.door_axis, q, x0 - self.door_anchor)

    # ------------------------------------------------------------------ rsl_rl interface
    def set_group_weights(self, w: torch.Tensor) -> None:
        """The weights of the scalar (logged) reward, copied to the CPU, where the groups are summed:
        the learner hands over its tensor on its own device (a GPU's, with ``device: cuda``)."""
        self.group_weights = torch.as_tensor(w, dtype=torch.float32).detach().to("cpu").reshape(3).clone()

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
            self.physics.reset_solver(np.flatnonzero(bad_np))
            contact[bad_np] = False
            st = np.ascontiguousarray(self.state.T)
        self._contact_np = contact
        if self.episode_length_buf is not self._ep_len_t:  # rsl_rl's runner may rebind it
            self._ep_len_t, self._ep_len_np = self.episode_length_buf, self.episode_length_buf.numpy()
        ep_len = self._ep_len_np
        ep_len += 1
        self._update_derived(st)

        # rewards: term x weight x dt, summed per group in term order (what torch's (N, T) @ one-hot
        # (T, 3) gave: tests/sim check it), all as (T, N) rows
        terms = self._rewards.rows(self, self.reward_terms)
        if any_bad:
            terms[:, bad_np] = 0.0
        scaled = terms * self._term_scale_col
        nb["ep_sums"] += scaled.T
        groups = np.zeros((len(GROUP_NAMES), self.num_envs))
        for g, members in enumerate(self._group_members):
            for k in members:
                groups[g] += scaled[k]
        groups32 = torch.from_numpy(np.ascontiguousarray(groups.T, dtype=np.float32))  # (N, 3), as groups.float()

        dones_np, time_outs_np = episodes.track(self, bad_np, ep_len)
        time_outs = torch.from_numpy(time_outs_np)

        extras: dict[str, Any] = {"reward_groups": groups32, "time_outs": time_outs}
        nbad = int(bad_np.sum()) if any_bad else 0
        log: dict[str, float] = {"Physics/resets": float(nbad)}
        # per-step mean hook-to-contact-target distance: whether exploration brings the hook to the object
        # (numpy's pairwise mean: within ~1e-16 relative of torch's, which costs a cold torch reduction)
        log["Metrics/ee_target_distance"] = float(self.ee_target_distance().mean())
        self.physics_resets_total += nbad
        finished_np = np.flatnonzero(dones_np & ~bad_np) if any_bad else np.flatnonzero(dones_np)
        extras["episodes"] = self._episode_records(torch.from_numpy(finished_np)) if finished_np.size else dict(self._empty_records)
        if finished_np.size:
            episodes.log_finished(self, finished_np, extras["episodes"], log)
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
        return derived.update(self, st, with_ee)

    def _update_derived_at(self, idn: np.ndarray) -> None:
        return derived.update_at(self, idn)

    def _derive(self, st: np.ndarray, idn: np.ndarray | None, with_ee: bool) -> tuple[dict, tuple]:
        return derived.derive(self, st, idn, with_ee)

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

    # ------------------------------------------------------------------ what the terms read (cgx.sim.mdp)
    rows = property(lambda self: self._rows, doc="this step's derived rows: (3, N) vectors, (N,) scalars (cgx.sim.managers.derived)")
    buffers = property(lambda self: self._np, doc="the env's per-env buffers as numpy views: act, prev, raw (N, 10), goal_dist0, ...")
    contact_row = property(lambda self: self._contact_np, doc="(N,) bool: base-object contact in this control step")
    yaw_cs_rows = property(lambda self: self._yaw_cs_np, doc="(cos, sin) of the base yaw, (N,) each")
    arm_q_default_col = property(lambda self: self._arm_q_default_col, doc="(6, 1) the arm's default joint positions")
    gravity_col = property(lambda self: self._gravity_col, doc="(3, 1) gravity's direction in the base frame")
    episode_length_row = property(lambda self: self.episode_length_buf.numpy(), doc="(N,) control steps of each env's episode")

    def goal_distance(self) -> np.ndarray:
        """(N,) object-goal distance, once a step."""
        return derived.goal_distance(self)

    def ee_target_distance(self) -> np.ndarray:
        """(N,) hook-to-contact-target distance, once a step."""
        return derived.ee_target_distance(self)


    def joint_limit_fraction(self) -> torch.Tensor:
        """(N,) fraction of the 6 arm joints within 10 % of their range from a position limit."""
        lo, hi = self.arm_range[:, 0], self.arm_range[:, 1]
        margin = 0.1 * (hi - lo)
        near = (self.arm_q < lo + margin) | (self.arm_q > hi - margin)
        return near.to(torch.float64).mean(dim=1)

    def _compute_obs(self) -> TensorDict:
        return observe.compute_obs(self)

    def _observe(self, reset_ids: np.ndarray | None, advance: bool) -> TensorDict:
        return observe.observe(self, reset_ids, advance)

    def _final_obs(self, ids: np.ndarray) -> dict[str, torch.Tensor]:
        return observe.final_obs(self, ids)



    # ------------------------------------------------------------------ episodes and resets
    def _episode_records(self, ids: torch.Tensor) -> dict[str, torch.Tensor]:
        return episodes.episode_records(self, ids)

    def reset(self) -> tuple[TensorDict, dict]:
        return self.reset_with(torch.arange(self.num_envs)), {}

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
        Returns the new observations (all envs, on the env's device). Used by the resets in ``step``, by tests and by the
        qualitative ``goals`` report (fixed poses, goals on a circle).

        Sampling: the env's seeded torch generator, one call for all the uniforms a reset needs
        (the numbers that one torch.rand call per quantity, in turn, would give: tests check), turned
        into samples by the cgx.sim.mdp.events functions (numpy arithmetic, torch's sqrt, cos, sin
        and atan2). The writes go through numpy views of the buffers (a torch advanced-index write
        costs ~8 us): a reset step stays cheap.
        """
        self._reset_with(env_ids, goals=goals, robot_pose=robot_pose, object_yaw=object_yaw, arm_q=arm_q,
                         contact_index=contact_index, friction=friction, mass=mass)
        return self.get_observations()  # on the env's device, as step's

    def _reset_with(self, env_ids: torch.Tensor | None = None, **kw: Any) -> TensorDict:
        """:meth:`reset_with`; ``rows_current``: only the reset envs' derived rows are recomputed."""
        return resets.reset_with(self, env_ids, **kw)

    def _write_models(self, ids: np.ndarray, friction: np.ndarray, mass: np.ndarray, base_mass: np.ndarray) -> None:
        return resets.write_models(self, ids, friction, mass, base_mass)


    # ------------------------------------------------------------------ checkpointing

    def state_dict(self) -> dict[str, Any]:
        """Everything that changes while the env runs (cgx.sim.managers.checkpoint)."""
        return checkpoint.state_dict(self)

    def load_state_dict(self, d: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` in place (the buffers keep their identity)."""
        return checkpoint.load_state_dict(self, d)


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
