"""Backend ``rollout``: N envs stepped by ``mujoco.rollout`` on a reused CPU thread pool.

Why this layout is fast on a CPU: one ``Rollout.rollout`` call per *structure group* steps those
envs through the substeps with the GIL released, reading initial states from and writing states
and sensor data into preallocated numpy buffers -- contiguous row slices, no copies. Models in one
call must be structurally identical (MuJoCo does not check), so the env lays envs out with every
group of structurally identical models in one contiguous slice; each env has its own model copy,
since mass and friction are randomised per env.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from cgx.sim.physics.host_params import HostObjectParams
from cgx.sim.scene import STATE_SPEC


class RolloutPhysics(HostObjectParams):
    """The models, buffers and thread pool of N envs; ``step`` runs one control step.

    ``base_models``: one compiled model per object variant (time step already set);
    ``env_variant``: each env's variant, laid out so that ``signatures`` (one per variant: models
    with equal signatures are structurally identical) form contiguous runs.
    """

    name = "rollout"

    def __init__(self, base_models: list[mujoco.MjModel], env_variant: list[int], signatures: list,
                 substeps: int, nthread: int = 1):
        self.num_envs = N = len(env_variant)
        self.substeps = int(substeps)
        self.models = [copy.deepcopy(base_models[v]) for v in env_variant]
        nthread = max(1, int(nthread))
        self.groups: list[tuple[int, int, list, list]] = []
        start = 0
        while start < N:
            sig = signatures[env_variant[start]]
            end = start
            while end < N and signatures[env_variant[end]] == sig:
                end += 1
            models = self.models[start:end]
            self.groups.append((start, end, models, [mujoco.MjData(models[0]) for _ in range(nthread)]))
            start = end
        self.nthread = nthread
        self.rollout = mj_rollout.Rollout(nthread=nthread if nthread > 1 else 0)
        m0 = base_models[0]
        self.nstate = mujoco.mj_stateSize(m0, STATE_SPEC)
        self.nu, self.nsens = m0.nu, m0.nsensordata
        self.state = np.zeros((N, self.nstate))  # the full-physics state each step starts from
        self.ctrl = np.zeros((N, self.substeps, self.nu))  # the controls of each substep
        self.state_out = np.zeros((N, self.substeps, self.nstate))
        self.sens_out = np.zeros((N, self.substeps, self.nsens))

    def step(self) -> None:
        """Every env through the substeps from ``state`` with ``ctrl``, into ``state_out`` and
        ``sens_out`` (the caller copies the last substep's state back)."""
        for s, e, models, datas in self.groups:
            self.rollout.rollout(models, datas, self.state[s:e], self.ctrl[s:e],
                                 control_spec=mujoco.mjtState.mjSTATE_CTRL.value, skip_checks=True,
                                 nstep=self.substeps, initial_warmstart=None, state=self.state_out[s:e],
                                 sensordata=self.sens_out[s:e], chunk_size=None)

    def reset_solver(self, ids: np.ndarray) -> None:
        """Nothing to forget: native MuJoCo starts its solver from the better of the warm start and
        the unconstrained acceleration, and resets an env whose acceleration goes bad itself."""

    def close(self) -> None:
        if self.rollout is not None:
            self.rollout.close()
            self.rollout = None
