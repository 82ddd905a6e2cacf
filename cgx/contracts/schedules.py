"""Reward-group weight schedules as pure functions of the update counter.

Why pure functions of plain dicts: the schedule travels inside the rsl_rl train_cfg (which is saved
with every run and hashed by the experiment manager), so it must be JSON data, and its value at an
update must be recomputable anywhere (the algorithm, the ``schedule`` report, tests) without
building a learner.

A schedule spec is one of

- ``{"kind": "constant", "value": v}``
- ``{"kind": "linear", "from": v0, "to": v1, "start": s, "end": e, "unit": "updates" | "fraction"}``:
  ``v0`` up to update ``s``, ``v1`` from update ``e`` on, linear in between. With
  ``unit="fraction"`` the window ends are fractions of the run's total updates, so that a short
  profile keeps the paper's window at the same relative place (the paper decays between updates
  5k and 10k of a ~15k-update run: fractions 1/3 and 2/3).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from cgx.contracts import FINAL_WEIGHTS, GROUP_NAMES, INITIAL_WEIGHTS, METHOD_GROUPS, SCHEDULED_METHODS, WINDOW_FRACTION
from cgx.errors import CgxError

KINDS = ("constant", "linear")
UNITS = ("updates", "fraction")


def constant(value: float, update: float) -> float:
    """The constant schedule: ``value`` at every update."""
    return float(value)


def linear_window(v_from: float, v_to: float, start: float, end: float, update: float) -> float:
    """``v_from`` until ``start``, ``v_to`` from ``end`` on, linear in between (update counts).

    A zero-length window (``start == end``) is a step at ``start``.
    """
    if end < start:
        raise ValueError(f"schedule window ends before it starts ({start} > {end})")
    if update >= end:
        return float(v_to)
    if update <= start:
        return float(v_from)
    frac = (update - start) / (end - start)
    return float(v_from + frac * (v_to - v_from))


def window_in_updates(spec: Mapping[str, Any], total_updates: int | None) -> tuple[float, float]:
    """The (start, end) of a linear spec in update counts, resolving fractions of ``total_updates``."""
    unit = spec.get("unit", "updates")
    start, end = float(spec["start"]), float(spec["end"])
    if unit == "fraction":
        if total_updates is None:
            raise CgxError("a schedule window given as fractions needs the run's total updates")
        return start * total_updates, end * total_updates
    return start, end


def validate(spec: Any, key: str = "schedule") -> dict:
    """Check a schedule spec; return it as a plain dict. Raises CgxError naming ``key``."""
    if not isinstance(spec, Mapping):
        raise CgxError(f"{key} = {spec!r}: a schedule must be a mapping with a 'kind'")
    kind = spec.get("kind")
    if kind not in KINDS:
        raise CgxError(f"{key}.kind = {kind!r}: must be one of {', '.join(KINDS)}")
    need = ("value",) if kind == "constant" else ("from", "to", "start", "end")
    allowed = set(need) | {"kind"} | ({"unit"} if kind == "linear" else set())
    for k in spec:
        if k not in allowed:
            raise CgxError(f"{key}.{k} = {spec[k]!r}: unknown key for a {kind} schedule (known: {', '.join(sorted(allowed))})")
    for k in need:
        v = spec.get(k)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise CgxError(f"{key}.{k} = {v!r}: must be a finite number")
    if kind == "linear":
        unit = spec.get("unit", "updates")
        if unit not in UNITS:
            raise CgxError(f"{key}.unit = {unit!r}: must be one of {', '.join(UNITS)}")
        if spec["start"] < 0 or spec["end"] < spec["start"]:
            raise CgxError(f"{key}: window [{spec['start']}, {spec['end']}] must satisfy 0 <= start <= end")
        if unit == "fraction" and spec["end"] > 1:
            raise CgxError(f"{key}.end = {spec['end']!r}: a fraction of the run must be at most 1")
    return dict(spec)


def value(spec: Mapping[str, Any], update: float, total_updates: int | None = None) -> float:
    """The value of a schedule spec at ``update`` (0-based count of updates done before this one)."""
    kind = spec["kind"]
    if kind == "constant":
        return constant(spec["value"], update)
    if kind == "linear":
        start, end = window_in_updates(spec, total_updates)
        return linear_window(spec["from"], spec["to"], start, end, update)
    raise CgxError(f"schedule kind {kind!r}: must be one of {', '.join(KINDS)}")


def weights(specs: Mapping[str, Mapping[str, Any]], names: list[str] | tuple[str, ...], update: float,
            total_updates: int | None = None) -> list[float]:
    """The weights of ``names`` at ``update``; a name without a spec has weight 0 (group not used)."""
    return [value(specs[n], update, total_updates) if n in specs else 0.0 for n in names]


# --- the methods' group schedules, built from the paper's weights (or experiments.yaml's) -----------

def resolve_weights(weights: Any) -> tuple[dict[str, float], dict[str, float], tuple[float, float]]:
    """(initial, final, window) from a cgx.config.WeightsConfig-like object; None fields (or None) are
    the paper's, and a partial mapping overrides only the groups it names."""
    initial = dict(INITIAL_WEIGHTS) | dict(getattr(weights, "initial", None) or {})
    final = dict(FINAL_WEIGHTS) | dict(getattr(weights, "final", None) or {})
    window = getattr(weights, "window", None) or WINDOW_FRACTION
    return initial, final, (float(window[0]), float(window[1]))


def fixed(groups: tuple[str, ...], weights: Any = None) -> dict[str, dict]:
    initial, _, _ = resolve_weights(weights)
    return {g: {"kind": "constant", "value": float(initial[g])} for g in groups}


def scheduled(groups: tuple[str, ...], weights: Any = None) -> dict[str, dict]:
    initial, final, (start, end) = resolve_weights(weights)
    out = {}
    for g in groups:
        if initial[g] == final[g]:
            out[g] = {"kind": "constant", "value": float(initial[g])}
        else:
            out[g] = {"kind": "linear", "from": float(initial[g]), "to": float(final[g]),
                      "start": start, "end": end, "unit": "fraction"}
    return out


def preset_schedules(method: str, weights: Any = None) -> dict[str, dict]:
    """The group schedules of a method preset: its groups (``METHOD_GROUPS``) fixed at the initial
    weights, or linear from the initial to the final weights over the window for the scheduled
    methods (``SCHEDULED_METHODS``); the numbers from ``weights`` (None: the paper's)."""
    shaped = scheduled if method in SCHEDULED_METHODS else fixed
    return shaped(METHOD_GROUPS[method], weights)


def preset_weights(method: str, update: float, total_updates: int) -> list[float]:
    """The paper's weights of every group (``GROUP_NAMES`` order) at ``update`` of a
    ``total_updates`` run of ``method``; a group the method does not use has weight 0."""
    return weights(preset_schedules(method), GROUP_NAMES, update, total_updates)
