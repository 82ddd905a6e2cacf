"""The outcome names of an env's finished episodes: its declared set, and the indices mapped through it.

Why every consumer maps through the env's own tuple (never through :data:`cgx.contracts.OUTCOMES`):
a task of your own declares other outcomes (``env.outcomes``), and index 1 of its set is not
``collision``. An env without the attribute declares cgx's set.
"""

from __future__ import annotations

from typing import Any, Iterable

from cgx.contracts import OUTCOMES
from cgx.contracts.outcome_sets import outcome_set
from cgx.errors import CgxError


def declared_outcomes(env: Any, task: str | None = None) -> tuple[str, ...]:
    """``env.outcomes`` checked (:func:`cgx.contracts.outcome_sets.outcome_set`), else OUTCOMES."""
    names = getattr(env, "outcomes", None)
    if names is None:
        return OUTCOMES
    return outcome_set(names, f"task {task!r}: env.outcomes" if task else "env.outcomes")


def outcome_names(values: Iterable[Any], outcomes: tuple[str, ...], task: str | None = None) -> list[str]:
    """The names of reported outcomes: indices into ``outcomes`` (the contract), or names in it.

    A value outside the set is a CgxError naming the task and the value: the env broke its own
    declaration, and nothing of that evaluation may reach the store."""
    out = []
    for value in values:
        if isinstance(value, str):
            name = value if value in outcomes else None
        else:
            i = int(value)
            name = outcomes[i] if 0 <= i < len(outcomes) else None
        if name is None:
            who = f"task {task!r}" if task else "the env"
            raise CgxError(f"{who} reported outcome {value!r}, outside the outcomes it declares "
                           f"({', '.join(f'{k}: {o}' for k, o in enumerate(outcomes))})")
        out.append(name)
    return out
