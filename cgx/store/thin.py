"""Which metrics rows the reports read: what ``cgx db export --for-reports`` keeps.

The training curves show at most :data:`CURVE_POINTS` updates per run (:func:`curve_updates`), so
an export for the reports needs only those rows of the curve metrics, plus the rows the schedule
and the diagnostics read whole. Here, beside the export, so that the export and the curves report
(``cgx.report.reports.build_curves``) use one definition.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from cgx.contracts import GROUP_NAMES

EPISODE_GROUP = "log/Episode_Group/"  # the env's per-episode group sums, as logged by the trainer

CURVE_POINTS = 200  # per curve at most: a 1200-update sweep of 40 runs stays a small CSV


def curve_updates(updates, max_points: int = CURVE_POINTS) -> np.ndarray:
    """The updates a training curve shows: all of them up to ``max_points``, else every k-th one
    (k = ceil(n / max_points)) and always the last, so the CSV holds exact values at the updates it
    lists (decimated, not smoothed)."""
    u = np.sort(np.asarray(list(updates)))
    if len(u) <= max_points:
        return u
    k = -(-len(u) // max_points)
    keep = u[k - 1::k]
    return keep if keep[-1] == u[-1] else np.append(keep, u[-1])


def curve_metric_names() -> list[str]:
    """The metrics the curves report (``build_curves``) reads."""
    return ["success_rate", "samples"] + [f"{p}{g}" for g in GROUP_NAMES for p in (EPISODE_GROUP, "reward/")]


def on_curve(metrics: pd.DataFrame) -> np.ndarray:
    """Which rows of a metrics table (run_id, update, name, ...) a training curve shows: the curve
    metrics at the updates :func:`curve_updates` keeps of *that run's* curve rows (boolean, per row).

    Per run, not over the union of the runs: an exported run holds only its kept updates already,
    and a union that mixes it with a run trained here (every update) would decimate on another grid
    and drop the exported run's points."""
    curve = metrics["name"].isin(curve_metric_names()).to_numpy()
    run, update = metrics["run_id"].to_numpy(), metrics["update"].to_numpy()
    keep = np.zeros(len(metrics), dtype=bool)
    for r in np.unique(run[curve]):  # one pass per run, not per row
        rows = curve & (run == r)
        keep[rows] = np.isin(update[rows], curve_updates(np.unique(update[rows])))
    return keep


def report_metric(names: pd.Series) -> pd.Series:
    """Which metric names any report reads (the curves', the weights, the heads' spreads, the
    hook-to-target distance): boolean, per row."""
    return (names.isin(curve_metric_names()) | names.str.startswith(("weight/", "loss/adv_std/"))
            | (names == "log/Metrics/ee_target_distance"))


def thin_for_reports(metrics: pd.DataFrame) -> pd.DataFrame:
    """The rows of a metrics table (run_id, update, name, value) that the reports read: the curve
    metrics at the updates :func:`on_curve` shows and every ``weight/*`` row (the schedule's
    knots are found across runs), plus every ``loss/adv_std/*`` row (each head's advantage spread,
    which with the weights gives each group's say in the update: reports/diagnostics/head_say.py)
    and every ``log/Metrics/ee_target_distance`` row (with those two, what ``cgx report course``
    bins). About 16 % of the table for 1200-update chair runs (weights and spreads are most of it),
    small enough to commit, and an import of it gives the same curves.csv and schedule.csv as the
    whole table."""
    keep = (metrics["name"].str.startswith(("weight/", "loss/adv_std/"))
            | (metrics["name"] == "log/Metrics/ee_target_distance")).to_numpy() | on_curve(metrics)
    return metrics[keep]
