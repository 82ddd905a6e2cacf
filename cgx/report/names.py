"""Display names and the canonical order of methods, tasks and outcomes in every report.

One place so that fig5, the table and the statistics all show methods in the paper's order
(PPO, PPO+WS, MC, MC+WS, then the ablations) with the same labels and colours.
"""

from __future__ import annotations

from cgx.contracts import OUTCOMES

# The order is the store's (cgx.store.reader.group_key, task_key: methods in cgx.contracts.METHODS
# order, then the variants; tasks in cgx.contracts.TASKS order); the names and colours are here.
METHOD_NAMES = {
    "ppo": "PPO",
    "ppo+ws": "PPO+WS",
    "mc": "MC",
    "mc+ws": "MC+WS",
    "mc+ws-noexp": "MC+WS (no exp.)",
}
TASK_NAMES = {
    "box_push": "Box pushing",
    "chair_transport": "Chair transport",
    "dishwasher_open": "Dishwasher opening",
    "toy_push": "Toy push",
}
OUTCOME_NAMES = {
    "success": "Success",
    "collision": "Collision",
    "tipover": "Tipover",
    "missed_contact": "Missed contact",
    "timeout": "Timeout",
}
# Okabe-Ito palette: distinguishable with the common colour-vision deficiencies and in greyscale.
OUTCOME_COLOURS = {
    "success": "#009E73",
    "collision": "#CC79A7",
    "tipover": "#D55E00",
    "missed_contact": "#E69F00",
    "timeout": "#0072B2",
}
METHOD_COLOURS = {
    "ppo": "#7F7F7F",
    "ppo+ws": "#56B4E9",
    "mc": "#E69F00",
    "mc+ws": "#0072B2",
    "mc+ws-noexp": "#CC79A7",
}
_EXTRA_COLOURS = ("#009E73", "#D55E00", "#F0E442", "#000000", "#882255", "#44AA99")

# Failure modes in the order fig5 and the table show them (the store's outcome precedence).
FAILURES = tuple(o for o in OUTCOMES if o != "success")
# The method the statistics compare against every baseline (the paper's proposal).
PROPOSED = "mc+ws"


def method_name(method: str) -> str:
    return METHOD_NAMES.get(method, method)


def task_name(task: str) -> str:
    return TASK_NAMES.get(task, task)


def outcome_name(outcome: str) -> str:
    return OUTCOME_NAMES.get(outcome, outcome.replace("_", " ").capitalize())


def label(method: str, variant: str = "") -> str:
    """The label of a (method, ablation variant) group: ``MC+WS`` or ``MC+WS [rawmix]``."""
    base = method_name(method)
    return f"{base} [{variant}]" if variant else base


def method_colour(method: str, variant: str = "", index: int = 0) -> str:
    if not variant and method in METHOD_COLOURS:
        return METHOD_COLOURS[method]
    return _EXTRA_COLOURS[index % len(_EXTRA_COLOURS)]
