"""Chair transport: push, pull or drag a chair (procedural + IKEA-style sets) to a 2-D goal.

The same reward terms and weights as box pushing (see box_push.py for the kernels and why); chairs
tip over, so ``tipover`` (tilt > 35 degrees) ends the episode. Which asset sets form the training
set comes from ``tasks.chair_transport.sets`` in experiments.yaml (paper: 100 procedural + 15 IKEA).

``tasks.chair_transport.rewards.ee_contact_tracking.params.sharp_std`` (shorthand
``contact_sharp_std``) adds a sharp kernel to the exploration term (the mean of
exp(-d / 0.5) and exp(-d / s)). The actor does not see which candidate was sampled, so it can only
maximise the reward averaged over the chair's candidates; with the broad kernel alone that optimum is
the candidates' centre, under the seat between the legs, where the hook touches nothing.
"""

from __future__ import annotations

from cgx.sim.tasks.box_push import reward_terms
from cgx.sim.tasks._common import EnvOptions, build_env
from cgx.sim.tasks.spec import TaskSpec


def task_spec() -> TaskSpec:
    """Chair transport as declared (experiments.yaml's changes: cgx.sim.tasks.spec.resolve)."""
    return TaskSpec(name="chair_transport", rewards=reward_terms())


def make_env(config, num_envs: int, seed: int, device: str = "cpu", **options):
    """The chair_transport env; ``options``: :class:`cgx.sim.tasks._common.EnvOptions`."""
    return build_env("chair_transport", task_spec, config, num_envs, seed, device, default_sets=["chairs-procedural", "chairs-ikea-style"],
                     options=EnvOptions.of("chair_transport", options))
