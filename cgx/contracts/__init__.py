"""What every layer agrees on: the reward groups, the episode outcomes and the paper's weights.

This package sits at the ground: it imports nothing from cgx but :mod:`cgx.errors`, and sim, rl,
experiments, the store and the reports import these names from here (never from one another), so
changing one of them is one edit that every layer sees.

- :data:`GROUP_NAMES`: the reward groups every env returns, in the column order of
  ``extras["reward_groups"]``, and the value heads of the multi-critic learner. The learner itself
  reads them from the env it is given (``env.group_names``); these are what cgx's envs declare.
- :data:`METHODS` and :data:`TASKS`: the names of the method presets and the tasks, in the order
  the reports show them; :data:`METHOD_GROUPS` and :data:`SCHEDULED_METHODS`: which groups each
  method uses and whether their weights follow the schedule (the presets' schedules are
  :func:`cgx.contracts.schedules.preset_schedules`; the rest of a preset is ``cgx.rl.methods``).
- :data:`OUTCOMES`: the classes of a finished episode of cgx's tasks; their
  ``extras["episodes"]["outcome"]`` indexes this tuple (another task's, its own ``env.outcomes``)
  and the store keeps the names. :data:`OUTCOME_PRECEDENCE` is the order in which they
  are judged (the first that applies wins; ``cgx.sim.mdp.outcomes`` implements it).
- The paper's group weights (:data:`INITIAL_WEIGHTS`, :data:`FINAL_WEIGHTS`) and its schedule
  window (:data:`PAPER_WINDOW_UPDATES` of a :data:`PAPER_TOTAL_UPDATES` run, i.e.
  :data:`WINDOW_FRACTION` of a run's own length).
- :mod:`cgx.contracts.schedules`: the weight-schedule specs (plain dicts inside a run's train_cfg)
  and their values at an update.
- :mod:`cgx.contracts.outcome_sets`: the rule for an outcome set, :data:`OUTCOMES` being cgx's own
  tasks' (a task of your own declares its own, ``env.outcomes``).
"""

from __future__ import annotations

GROUP_NAMES = ("task", "exploration", "regularisation")

METHODS = ("ppo", "ppo+ws", "mc", "mc+ws", "mc+ws-noexp")
"""The method presets (``cgx.rl.methods.PRESETS``), in the paper's order (the reports' order too)."""
METHOD_GROUPS = {
    "ppo": GROUP_NAMES, "ppo+ws": GROUP_NAMES, "mc": GROUP_NAMES, "mc+ws": GROUP_NAMES,
    "mc+ws-noexp": ("task", "regularisation"),  # without the exploration group (no contact guidance)
}
"""The reward groups each method uses."""
SCHEDULED_METHODS = ("ppo+ws", "mc+ws", "mc+ws-noexp")
"""The methods whose group weights follow the schedule (the others keep the initial weights)."""
TASKS = ("box_push", "chair_transport", "dishwasher_open", "toy_push")
"""The tasks (``cgx.sim.tasks.TASKS``), in the reports' order."""

OUTCOMES = ("success", "collision", "tipover", "missed_contact", "timeout")
SUCCESS, COLLISION, TIPOVER, MISSED_CONTACT, TIMEOUT = range(len(OUTCOMES))

OUTCOME_PRECEDENCE = ("collision", "tipover", "success", "missed_contact", "timeout")
"""The order in which a finished episode's outcome is judged; the first that applies wins:

1. ``collision``: the base touched the object. First because it breaks the task's rule (only the
   arm may manipulate) whatever else happened.
2. ``tipover``: the object tilted more than 35 degrees at some point; a failure even when the
   fallen object lies within the goal radius.
3. ``success``: the object ends the episode within the success radius of the goal.
4. ``missed_contact``: the object moved less than the minimum displacement from where it started.
5. ``timeout``: none of the above when the time ran out.
"""

INITIAL_WEIGHTS = {"task": 0.75, "exploration": 0.10, "regularisation": 0.15}
"""Group weights at the start (and throughout, for the fixed-weight methods)."""
FINAL_WEIGHTS = {"task": 0.75, "exploration": 0.01, "regularisation": 0.24}
"""Group weights after the schedule window."""
PAPER_WINDOW_UPDATES = (5000, 10000)
"""The paper's linear window, in updates ..."""
PAPER_TOTAL_UPDATES = 15000
"""... of a run this long (the `paper` profile); the window scales with a run's own length."""
WINDOW_FRACTION = (PAPER_WINDOW_UPDATES[0] / PAPER_TOTAL_UPDATES, PAPER_WINDOW_UPDATES[1] / PAPER_TOTAL_UPDATES)

__all__ = ["GROUP_NAMES", "METHODS", "METHOD_GROUPS", "SCHEDULED_METHODS", "TASKS", "OUTCOMES", "SUCCESS", "COLLISION", "TIPOVER", "MISSED_CONTACT", "TIMEOUT",
           "OUTCOME_PRECEDENCE", "INITIAL_WEIGHTS", "FINAL_WEIGHTS", "PAPER_WINDOW_UPDATES", "PAPER_TOTAL_UPDATES",
           "WINDOW_FRACTION"]
