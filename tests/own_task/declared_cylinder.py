"""A MuJoCo task of one's own, declared as data: push a cylinder (a mesh brought in with
``cgx assets import``) to a goal, with cgx's robot, env and terms.

Registered with two lines in experiments.yaml (no env code)::

    tasks:
      cylinder_mj:
        sets: [cylinders]                      # cgx assets import cyl.stl --set cylinders --kind box
        spec: declared_cylinder:task_spec

The spec starts from box pushing's terms and changes what differs for a light, rolling object.
"""

from __future__ import annotations

from cgx.sim.tasks.box_push import reward_terms
from cgx.sim.tasks.spec import TaskSpec


def task_spec() -> TaskSpec:
    spec = TaskSpec(name="cylinder_mj", rewards=reward_terms())
    spec.reward("object_velocity_to_goal").params["max_speed"] = 0.5  # a cylinder rolls: pay less for speed
    spec.events["reset_object"].params["goal_radius"] = 1.0
    spec.events["randomize_mass"].params["range"] = (1.0, 2.0)
    spec.sim["episode_length_s"] = 4.0
    return spec


def not_a_spec() -> dict:
    return {"rewards": []}
