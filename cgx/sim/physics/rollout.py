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

from cgx.sim.scene import STATE_SPEC


class RolloutPhysics:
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

    # ------------------------------------------------------------ randomised object parameters
    def bind_object_params(self, body_index, geom_index: list) -> None:
        """Which entries :meth:`write_object_params` writes: ``body_index`` into body_mass and
        body_inertia (the same bodies in every env), ``geom_index[i]`` into env i's sliding friction.
        Numpy views of each model's arrays are made once here: an MjModel attribute access builds a
        new array object each time."""
        self._body_index = body_index
        self._views = [(m.geom_friction[:, 0], m.body_mass, m.body_inertia, g) for m, g in zip(self.models, geom_index)]

    def write_object_params(self, ids: np.ndarray, friction: np.ndarray, masses: np.ndarray,
                            inertias: np.ndarray) -> None:
        """Env ``ids[k]`` gets ``friction[k]`` on its object geoms and ``masses[k]``,
        ``inertias[k]`` on the bound bodies. The one per-env loop outside MuJoCo: each env's MjModel
        is a separate C struct, so the writes cannot be batched; one write each per env."""
        b = self._body_index
        for k, i in enumerate(ids.tolist()):
            fv, mv, iv, g = self._views[i]
            fv[g] = friction[k]
            mv[b] = masses[k]
            iv[b] = inertias[k]

    def object_params(self) -> dict:
        """Copies of every env's randomised values (a checkpoint carries them)."""
        b = self._body_index
        return {"friction": [fv[g].copy() for fv, _, _, g in self._views],
                "mass": np.stack([mv[b] for _, mv, _, _ in self._views]),
                "inertia": np.stack([iv[b] for _, _, iv, _ in self._views])}

    def load_object_params(self, d: dict) -> None:
        b = self._body_index
        for (fv, mv, iv, g), f, m, i in zip(self._views, d["friction"], d["mass"], d["inertia"]):
            fv[g], mv[b], iv[b] = f, m, i

    def close(self) -> None:
        if self.rollout is not None:
            self.rollout.close()
            self.rollout = None
