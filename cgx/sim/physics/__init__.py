"""Physics backends: what steps N envs' MuJoCo models through a control step.

The env (``cgx.sim.vec_env.CgxVecEnv``) owns the task: resets, observations, rewards, outcomes.
A backend owns the models and the simulator: the per-env model copies and their randomised
object parameters, the buffers the state and controls live in, and one ``step`` that advances every
env by a control step's substeps and records the base-object contact sensor. ``rollout`` is
MuJoCo's threaded ``mujoco.rollout`` on the CPU (:mod:`cgx.sim.physics.rollout`).
"""

from cgx.sim.physics.rollout import RolloutPhysics

__all__ = ["RolloutPhysics"]
