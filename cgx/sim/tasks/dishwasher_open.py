"""Dishwasher opening: pull the hinged door from closed (vertical) to open (horizontal).

The tracked "object" is the door handle: its goal is where the handle is with the door fully open
(pi/2), so the paper's task terms apply unchanged (handle velocity towards that point 10.0, handle
position tracking 15.0; see box_push.py for the kernels). Exploration and regularisation as in the
other tasks; the contact candidates lie on the door and its handle.

Outcomes: ``success`` when the handle ends within 0.15 m of its open position (the door within about
12 degrees of horizontal for cgx's ~0.7 m door: the handle of a horizontal door is ~5 cm above the
floor, below the 0.15 m hook-height limit, so "horizontal" needs this tolerance; the 0.2 m radius of
the free-object tasks would accept a door barely three quarters open); ``missed_contact`` when the handle moved less than 0.2 m; no ``tipover`` (the casing
is fixed). Each step also records the fraction of the 6 arm joints within 10 % of a position limit;
its episode mean is ``extras["episodes"]["joint_limit_fraction"]`` (the paper's dishwasher
comparison of how close to its joint limits each method drives the arm).
"""

from __future__ import annotations

from cgx.sim.tasks.box_push import reward_terms
from cgx.sim.tasks._common import EnvOptions, build_env
from cgx.sim.tasks.spec import TaskSpec, default_events, default_terminations


def task_spec() -> TaskSpec:
    """Dishwasher opening as declared: the box's terms; no tipover (the casing is fixed), the robot
    in front of the door facing it, closer and straighter than around a box (experiments.yaml's
    changes: cgx.sim.tasks.spec.resolve)."""
    spec = TaskSpec(name="dishwasher_open", rewards=reward_terms())
    spec.terminations = default_terminations()
    spec.terminations["object_tipped"].enabled = False
    spec.events = default_events()
    spec.events["reset_object"].params.update(random_yaw=False, goal_radius=0.0)
    spec.events["reset_robot"].params.update(spread=0.3, yaw_noise=0.3)
    spec.outcome_rules.update(success_radius=0.15, joint_limit_fraction=True)
    spec.sim["episode_length_s"] = 10.0
    return spec


def make_env(config, num_envs: int, seed: int, device: str = "cpu", **options):
    """The dishwasher_open env; ``options``: :class:`cgx.sim.tasks._common.EnvOptions`."""
    return build_env("dishwasher_open", task_spec, config, num_envs, seed, device, default_sets=["dishwasher"],
                     options=EnvOptions.of("dishwasher_open", options))
