"""Outcome sets as data: the names a task's episodes may end in, checked by one rule for every layer.

cgx's own tasks end in :data:`cgx.contracts.OUTCOMES`; a task of your own declares its own tuple
(``env.outcomes``), which the env's ``extras["episodes"]["outcome"]`` indices index, the store
keeps with each run and the reports draw. A name becomes a column of the reports' CSVs
(``<name>_mean``) and a training metric (``outcome/<name>``), hence the spelling rule and the
reserved names: an outcome called ``episodes`` would overwrite the episode count beside it.
"""

from __future__ import annotations

import re
from typing import Any

from cgx.contracts import OUTCOMES
from cgx.errors import CgxError

NAME = re.compile(r"^[a-z][a-z0-9_]*$")
"""An outcome name: lower-case letters, digits and underscores, a letter first."""
RESERVED = ("task", "method", "variant", "label", "seed", "run_id", "profile", "status", "checkpoint", "updates",
            "total_updates", "train_min", "episodes", "episodes_per_seed", "completion_time", "n_seeds",
            "outcome", "running")
"""Column names of the reports (and the goals figure's "still running") that an outcome may not take."""


def outcome_set(names: Any, where: str) -> tuple[str, ...]:
    """``names`` as a tuple, checked: a non-empty list or tuple of distinct outcome names.

    ``where`` names the owner in the one-line error (``task 'cylinder_push': env.outcomes``)."""
    if isinstance(names, str) or not isinstance(names, (list, tuple)) or not names:
        raise CgxError(f"{where} = {names!r}: must be a non-empty tuple of outcome names, e.g. {OUTCOMES!r}")
    for name in names:
        if not isinstance(name, str) or not NAME.match(name):
            raise CgxError(f"{where}: {name!r} is not an outcome name (lower-case letters, digits and '_', "
                           "a letter first)")
        if name in RESERVED:
            raise CgxError(f"{where}: {name!r} is a column of the reports; name the outcome otherwise")
    twice = next((n for i, n in enumerate(names) if n in names[:i]), None)
    if twice is not None:
        raise CgxError(f"{where}: outcome {twice!r} is named twice")
    return tuple(names)
