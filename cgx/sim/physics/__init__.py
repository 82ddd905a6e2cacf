"""Physics backends: what steps N envs' MuJoCo models through a control step.

The env (``cgx.sim.vec_env.CgxVecEnv``) owns the task: resets, observations, rewards, outcomes.
A backend owns the models and the simulator: the per-env model copies and their randomised
object parameters, the buffers the state and controls live in, and one ``step`` that advances every
env by a control step's substeps and records the base-object contact sensor. :class:`Physics` is
the interface the env uses, and nothing else of a backend; ``rollout`` is MuJoCo's threaded
``mujoco.rollout`` on the CPU (:mod:`cgx.sim.physics.rollout`); ``warp`` is MuJoCo Warp on a GPU or
Warp's CPU device (:mod:`cgx.sim.physics.warp`, the ``gpu`` extra).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from cgx.errors import CgxError
from cgx.sim.physics.rollout import RolloutPhysics

__all__ = ["BACKENDS", "Physics", "RolloutPhysics", "make_physics"]

BACKENDS = ("rollout", "warp")


class Physics(Protocol):
    """What the env reads and writes of a backend.

    Buffers, each env one row (MuJoCo's full-physics state layout, ``cgx.sim.scene.STATE_SPEC``):
    ``state`` (N, nstate), the state every env starts its next control step from (the env writes
    resets into it and copies the step's last substep back); ``ctrl`` (N, substeps, nu), the
    controls of each substep; ``state_out`` (N, substeps, nstate) and ``sens_out`` (N, substeps,
    nsens), what ``step`` wrote (the base-object contact sensor is a column of ``sens_out``).
    """

    name: str
    num_envs: int
    substeps: int
    nstate: int
    nu: int
    nsens: int
    models: list  # the per-env MuJoCo models (host), whose object parameters the resets randomise
    state: np.ndarray
    ctrl: np.ndarray
    state_out: np.ndarray
    sens_out: np.ndarray

    def step(self) -> None:
        """Every env through the substeps from ``state`` with ``ctrl``, into ``state_out``, ``sens_out``."""

    def reset_solver(self, ids: np.ndarray) -> None:
        """Forget what the simulator carries between steps for envs ``ids`` besides their state (the
        constraint solver's warm start): the env reset them after a physics failure, and a NaN warm
        start would fail them again at once."""

    def bind_object_params(self, body_index: Any, geom_index: list) -> None:
        """Which bodies' mass and inertia, and which of each env's geoms' friction, the resets write."""

    def write_object_params(self, ids: np.ndarray, friction: np.ndarray, masses: np.ndarray,
                            inertias: np.ndarray) -> None:
        """The resets' randomised values of envs ``ids`` (one row each)."""

    def object_params(self) -> dict:
        """Copies of every env's randomised values (a checkpoint carries them)."""

    def load_object_params(self, d: dict) -> None:
        """Restore :meth:`object_params`."""

    def close(self) -> None:
        """Release the simulator (threads, device memory)."""


def make_physics(backend: str, base_models: list, env_variant: list[int], signatures: list, substeps: int,
                 sim_threads: int = 1, device: str = "cpu") -> Physics:
    """The backend ``backend`` over these models (``device``: where ``warp`` runs; ``rollout`` is
    on the CPU and uses ``sim_threads`` threads)."""
    if backend == "rollout":
        return RolloutPhysics(base_models, env_variant, signatures, substeps, nthread=sim_threads)
    if backend == "warp":
        try:  # an optional extra: imported only when chosen
            from cgx.sim.physics.warp import WarpPhysics
        except ImportError as err:
            raise CgxError(f"backend warp needs MuJoCo Warp: pip install -e '.[gpu]' ({err})") from None
        return WarpPhysics(base_models, env_variant, signatures, substeps, device=device)
    raise CgxError(f"unknown physics backend {backend!r} (known: {', '.join(BACKENDS)})")
