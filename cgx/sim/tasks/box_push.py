"""Box pushing: push a box (the ``boxes`` asset set) to a 2-D goal within 2 m.

Reward terms (paper weights; each term x weight x 0.02 s as Isaac Lab's reward manager does):

task group
  - object velocity towards the goal, weight 10.0: the box's xy speed along the goal direction,
    clipped to +-1 m/s (paper: "object velocity to goal"; the clip is cgx's choice).
  - object position tracking, weight 15.0: 1 - tanh(d / 1.0 m) of the box-goal distance d. The paper
    does not state the kernel; tanh with a 1 m scale keeps a slope over the whole 2 m goal disk.
exploration group
  - end-effector tracking of the sampled contact point, weight 3.0: exp(-d / 0.5 m) of the hook-point
    distance d. Why this kernel: the robot starts about an arm's length from the object, so the term
    must still pay there. A Gaussian exp(-d^2 / 0.1) is 0.08 at 0.5 m and 5e-5 at 1 m (a prototype
    collected almost no signal); the Laplacian exp(-d / 0.5) is 0.37 at 0.5 m and 0.14 at 1 m, with a
    sharp peak at contact.
regularisation group
  - base action rate, weight -2.0: sum of squared changes of the 4 base actions.
  - arm action rate, weight -0.5: sum of squared changes of the 6 arm actions.
  - hook height, weight -5000: exp(max(0, 0.15 - z_ee)) - 1 (paper's formula).
  - action limits, weight -1.0: sum over the 10 dimensions of max(0, |a| - 1) of the policy's raw
    action (the env clips to [-1, 1]).

Declared off (weight 0; cgx's, not the paper's; switched on by a weight, see cgx.sim.tasks.spec):
  - base contact (regularisation): 1 on a step the base touches the object, for use with the
    ``base_contact`` termination off.
  - failure termination (task): 1 on the step an episode fails (a terminating collision or tipover).
"""

from __future__ import annotations

from cgx.sim.mdp import rewards as r
from cgx.sim.tasks._common import EnvOptions, build_env
from cgx.sim.tasks.spec import RewardTerm, TaskSpec


def reward_terms() -> list[RewardTerm]:
    """The paper's reward terms and weights, shared by all three tasks, and cgx's two terms that
    are off unless a config gives them a weight."""
    return [
        RewardTerm("object_velocity_to_goal", r.object_velocity_to_goal, 10.0, "task", {"max_speed": 1.0}),
        RewardTerm("object_position_tracking", r.object_position_tracking, 15.0, "task", {"std": 1.0}),
        RewardTerm("ee_contact_tracking", r.ee_contact_tracking, 3.0, "exploration", {"std": 0.5}),
        RewardTerm("base_action_rate", r.action_rate, -2.0, "regularisation", {"dims": slice(0, 4)}),
        RewardTerm("arm_action_rate", r.action_rate, -0.5, "regularisation", {"dims": slice(4, 10)}),
        RewardTerm("hook_height", r.hook_height, -5000.0, "regularisation", {"min_height": 0.15}),
        RewardTerm("action_limits", r.action_limits, -1.0, "regularisation"),
        RewardTerm("base_contact", r.base_contact, 0.0, "regularisation"),
        RewardTerm("failure_termination", r.failure_termination, 0.0, "task"),
    ]


def task_spec() -> TaskSpec:
    """Box pushing as declared (experiments.yaml's changes: cgx.sim.tasks.spec.resolve)."""
    return TaskSpec(name="box_push", rewards=reward_terms())


def make_env(config, num_envs: int, seed: int, device: str = "cpu", **options):
    """The box_push env; ``options``: :class:`cgx.sim.tasks._common.EnvOptions`."""
    return build_env("box_push", task_spec, config, num_envs, seed, device, default_sets=["boxes"],
                     options=EnvOptions.of("box_push", options))
