"""One run's course: how a long run got where it ended, not only where it ended.

Why a report of its own: the question a long run answers ("does MC+WS at the paper's weights learn
once it is given the paper's 15k updates?") is about *when* things happen against the weight
schedule: when the hook reaches the object, when each head's advantages carry signal, and whether
the evaluated policy follows. fig5 shows only the last checkpoint.

What it reads (all of it in the store, and kept by ``cgx db export --for-reports``):

- the evaluation episodes of every evaluated checkpoint (``cgx eval --run ID --checkpoint U``):
  the outcome mix with the mean action (or sampled actions);
- the training metrics ``log/Metrics/ee_target_distance`` (the mean hook-to-contact-target
  distance of the update's steps), ``loss/adv_std/<group>`` (each head's advantage spread before
  normalisation) and ``weight/<group>`` (the schedule as it ran), averaged over bins of updates.

The CSV is long: one row per (update, series, value); ``series`` is ``eval/<outcome>`` (a fraction
of that checkpoint's episodes; ``episodes`` gives their number), ``ee_target_distance``,
``adv_std/<group>`` or ``weight/<group>`` (bin means; ``update`` is the bin's last update), or
``planned/<group>``: the knots of the weight schedule the run's stored config planned.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from cgx.errors import CgxError
from cgx.report import figures
from cgx.report.names import label, task_name
from cgx.report.reports import Report
from cgx.store import Store

EE_DISTANCE = "log/Metrics/ee_target_distance"
ADV_STD = "loss/adv_std/"
WEIGHT = "weight/"
GROUP_ORDER = ("task", "exploration", "regularisation")


def course_metric_names(groups=GROUP_ORDER) -> list[str]:
    """The training metrics this report reads (the export keeps every row of them)."""
    return [EE_DISTANCE] + [f"{p}{g}" for p in (ADV_STD, WEIGHT) for g in groups]


def _binned(m: pd.DataFrame, bin_updates: int) -> pd.DataFrame:
    """Mean of each metric over bins of ``bin_updates`` updates; a bin is known by its last update
    present (so a run stopped mid-bin shows where it stopped)."""
    b = (m["update"] - 1) // bin_updates
    g = m.assign(bin=b).groupby(["name", "bin"], sort=True)
    out = g.agg(update=("update", "max"), value=("value", "mean")).reset_index()
    return out[["update", "name", "value"]]


def build_course(store: Store, run_id: int, *, deterministic: bool = True, bin_updates: int = 100):
    """The course of run ``run_id``: its evaluated checkpoints' outcome mix and its binned training
    metrics, one figure with the schedule's window shaded on every panel."""
    runs = store.all_runs()
    row = runs[runs["run_id"] == int(run_id)]
    if row.empty:
        raise CgxError(f"{store.path}: no run {run_id} (see `cgx status`)")
    r = row.iloc[0]
    ep = store.episodes_of([int(run_id)], deterministic)
    rule = "mean action" if deterministic else "sampled actions"
    metrics = store.metrics_of([int(run_id)], course_metric_names())
    if ep.empty and metrics.empty:
        raise CgxError(f"{store.path}: run {run_id} has neither evaluation episodes ({rule}) nor training metrics")
    parts = []
    notes = []
    if not ep.empty:
        counts = ep.groupby("checkpoint")["outcome"].value_counts().unstack(fill_value=0)
        n = counts.sum(axis=1)
        for outcome in counts.columns:
            parts.append(pd.DataFrame({"update": counts.index, "series": f"eval/{outcome}",
                                       "value": (counts[outcome] / n).to_numpy()}))
        parts.append(pd.DataFrame({"update": n.index, "series": "episodes", "value": n.to_numpy().astype(float)}))
    else:
        notes.append(f"run {run_id}: no evaluation episodes with the {rule}; evaluate checkpoints with "
                     f"`cgx eval --run {run_id} --checkpoint U`")
    if not metrics.empty:
        binned = _binned(metrics, int(bin_updates))
        binned["series"] = (binned["name"].str.replace(ADV_STD, "adv_std/", regex=False)
                            .str.replace(EE_DISTANCE, "ee_target_distance", regex=False))
        parts.append(binned[["update", "series", "value"]])
    else:
        notes.append(f"run {run_id}: no training metrics in the store (an export without them?)")
    planned = planned_weights(json.loads(r["config_json"]) if isinstance(r["config_json"], str) else {},
                              int(r["total_updates"]))
    if not planned.empty:
        parts.append(planned.assign(series="planned/" + planned["group"])[["update", "series", "value"]])
    data = pd.concat(parts, ignore_index=True)
    data["update"] = data["update"].astype(int)
    data = data.sort_values(["series", "update"], kind="stable").reset_index(drop=True)
    window = _window(metrics) if planned.empty else _planned_window(planned)
    title = f"{task_name(r['task'])}: {label(r['method'], r['variant'])}, seed {int(r['seed'])} (run {int(run_id)})"
    sub = (f"{int(r['updates'])}/{int(r['total_updates'])} updates; evaluation: {rule}; "
           f"training metrics: means over {int(bin_updates)} updates")
    fig = figures.course(data, title, sub, window, int(r["total_updates"]))
    return Report("course", data, fig, notes=notes)


def planned_weights(config: dict, total_updates: int) -> pd.DataFrame:
    """The run's group-weight schedule as planned (its stored learner config), as the knots of a
    piecewise-linear curve: (group, update, value). Empty where the config holds no schedules."""
    specs = config.get("train_cfg", {}).get("algorithm", {}).get("group_schedules") or {}
    rows = []
    for group, spec in specs.items():
        if spec.get("kind") == "constant":
            rows += [(group, 0, spec["value"]), (group, total_updates, spec["value"])]
        elif spec.get("kind") == "linear":
            scale = total_updates if spec.get("unit", "updates") == "fraction" else 1
            start, end = float(spec["start"]) * scale, float(spec["end"]) * scale
            rows += [(group, 0, spec["from"]), (group, start, spec["from"]), (group, end, spec["to"]),
                     (group, max(total_updates, end), spec["to"])]
    return pd.DataFrame(rows, columns=["group", "update", "value"])


def _planned_window(planned: pd.DataFrame) -> tuple[int, int] | None:
    """(first, last) update of the planned schedule's moving part (None: all weights fixed)."""
    return _moving_span(planned.rename(columns={"group": "name"}), tol=0.0)


def _window(metrics: pd.DataFrame, tol: float = 1e-9) -> tuple[int, int] | None:
    """(first, last) update at which any logged group weight changed: the schedule's window as it
    ran (None for fixed weights or no weight rows)."""
    return _moving_span(metrics[metrics["name"].str.startswith(WEIGHT)], tol)


def _moving_span(rows: pd.DataFrame, tol: float) -> tuple[int, int] | None:
    """(first, last) update between which some series (rows of name, update, value) changes by
    more than ``tol`` from one row to the next; None if none does."""
    moving = []
    for _, s in rows.sort_values("update").groupby("name"):
        v, u = s["value"].to_numpy(), s["update"].to_numpy()
        changed = np.flatnonzero(np.abs(np.diff(v)) > tol)
        if changed.size:
            moving += [int(u[changed[0]]), int(u[changed[-1] + 1])]
    return (min(moving), max(moving)) if moving else None
