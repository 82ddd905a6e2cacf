"""Display names and the canonical order of methods, tasks and outcomes in every report.

One place so that fig5, the table and the statistics all show methods in the paper's order
(PPO, PPO+WS, MC, MC+WS, then the ablations) with the same labels and colours.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator, Mapping, Sequence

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
# One colour per method in every figure, whatever its variant, and none of them an outcome's colour
# (Paul Tol's muted scheme minus the hues OUTCOME_COLOURS uses): a bar or line of MC+WS is indigo in
# fig5's neighbours, the curves, the statistics and the dishwasher figure alike.
METHOD_COLOURS = {
    "ppo": "#777777",
    "ppo+ws": "#88CCEE",
    "mc": "#DDCC77",
    "mc+ws": "#332288",
    "mc+ws-noexp": "#AA4499",
}
_EXTRA_COLOURS = ("#117733", "#882255", "#999933", "#44AA99", "#661100", "#6699CC")  # methods of your own
# The outcomes of a task of your own: the Okabe-Ito hues cgx's outcomes leave free, each hatched, so
# that none reads as one of cgx's five and two of them stay apart beyond three hues (the hatch
# changes every three outcomes). The hatch is drawn in the bar's edge colour, dark grey.
_OWN_OUTCOME_COLOURS = ("#56B4E9", "#F0E442", "#999999")
_OWN_OUTCOME_HATCHES = ("///", "...", "xxx", "\\\\\\", "+++", "ooo")

# Failure modes in the order fig5 and the table show them (the store's outcome precedence).
FAILURES = tuple(o for o in OUTCOMES if o != "success")
# The method the statistics compare against every baseline (the paper's proposal).
PROPOSED = "mc+ws"


def method_name(method: str) -> str:
    return METHOD_NAMES.get(method, method)


def task_name(task: str) -> str:
    return TASK_NAMES.get(task, task.replace("_", " ").capitalize())  # a task of your own: "Cylinder push"


def outcome_name(outcome: str) -> str:
    return OUTCOME_NAMES.get(outcome, outcome.replace("_", " ").capitalize())


def outcome_styles(outcomes: Sequence[str]) -> dict[str, dict]:
    """The matplotlib bar keywords of each outcome of a figure: cgx's outcomes their colour; a
    task's own, by its place among the own ones in ``outcomes``, a free hue and a hatch."""
    styles: dict[str, dict] = {}
    own = [o for o in outcomes if o not in OUTCOME_COLOURS]
    for o in outcomes:
        if o in OUTCOME_COLOURS:
            styles[o] = {"color": OUTCOME_COLOURS[o]}
            continue
        k = own.index(o)
        styles[o] = {"color": _OWN_OUTCOME_COLOURS[k % len(_OWN_OUTCOME_COLOURS)],
                     "hatch": _OWN_OUTCOME_HATCHES[(k // len(_OWN_OUTCOME_COLOURS)) % len(_OWN_OUTCOME_HATCHES)],
                     "edgecolor": "#333333"}
    return styles


# variant -> its short label while a named report selection is drawn (see short_labels)
_SHORT: dict[str, str] = {}


@contextmanager
def short_labels(labels: Mapping[str, str]) -> Iterator[None]:
    """Within the block, a variant named in ``labels`` shows as its short label (``""``: the method
    alone): a report selection's figures say ``MC+WS`` where the setting is named once, above them."""
    saved = dict(_SHORT)
    _SHORT.clear()
    _SHORT.update(labels)
    try:
        yield
    finally:
        _SHORT.clear()
        _SHORT.update(saved)


def label_rank(variant: str) -> int:
    """Where the variant's short label stands among the selection's non-empty labels (their order
    in ``labels``: a sweep's rows read 5, 25, 100, not by name); -1 for every other variant, which
    keeps the method order."""
    shown = [v for v, s in _SHORT.items() if s]
    return shown.index(variant) if variant in shown else -1


def label(method: str, variant: str = "") -> str:
    """The label of a (method, ablation variant) group: ``MC+WS`` or ``MC+WS [rawmix]``."""
    base = method_name(method)
    shown = _SHORT.get(variant, variant)
    return f"{base} [{shown}]" if shown else base


def method_colour(method: str, variant: str = "", index: int = 0) -> str:
    """The method's colour (the same for each of its variants); a method cgx does not know gets one
    of the extra colours by its position ``index`` in the figure."""
    if method in METHOD_COLOURS:
        return METHOD_COLOURS[method]
    return _EXTRA_COLOURS[index % len(_EXTRA_COLOURS)]
