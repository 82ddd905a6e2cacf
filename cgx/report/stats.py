"""Statistics of the reports, as pure functions of arrays and data frames (no plotting, no I/O).

Two levels of aggregation, as the paper does it:

1. per seed (one trained run): the fraction of its evaluation episodes ending in each outcome,
   its mean completion time over successful episodes, and so on;
2. over seeds: the mean and the sample standard deviation (ddof=1; undefined, NaN, for one seed)
   of those per-seed numbers. The error bars of fig5 are this standard deviation.

The seed, not the episode, is the unit of replication: episodes of one policy are not independent
samples of "the method".

Aggregate statistics follow rliable (Agarwal et al., 2021, "Deep RL at the edge of the
statistical precipice"): the interquartile mean (IQM, the 25 % trimmed mean over all runs of all
tasks) with percentile confidence intervals from a *stratified* bootstrap (runs are resampled
within each task), and the probability of improvement P(X > Y) (the Mann-Whitney U statistic over
run pairs, ties counting one half, averaged over tasks) with an independent stratified bootstrap.
The installed ``rliable.library`` cannot be imported beside our pandas (its ``arch`` dependency
fails), so the bootstrap is implemented here with numpy, vectorised over replicates; the point
estimates equal ``rliable.metrics.aggregate_iqm`` / ``probability_of_improvement`` (tested).
Unlike rliable's matrices, tasks may hold different numbers of runs (strata are a list).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from cgx.contracts import OUTCOMES

GROUP = ["task", "method", "variant"]

Strata = Sequence[np.ndarray]
"""Scores of one method: one 1-D array per task (stratum), one entry per run (seed)."""


# ---------------------------------------------------------------------------------------------
# Per seed, then over seeds
# ---------------------------------------------------------------------------------------------


def seed_rates(episodes: pd.DataFrame, outcomes: Sequence[str] = OUTCOMES) -> pd.DataFrame:
    """Per (task, method, variant, seed): the rate of each outcome, episodes, completion time.

    ``episodes`` needs columns task, method, variant, seed, outcome, success, completion_time.
    Outcomes not in ``outcomes`` (written by a newer cgx) get their own column after the known
    ones rather than vanishing from the rates.
    """
    keys = GROUP + ["seed"]
    extra = sorted(set(episodes["outcome"].unique()) - set(outcomes))
    cols = list(outcomes) + extra
    counts = pd.crosstab([episodes[k] for k in keys], episodes["outcome"])
    counts = counts.reindex(columns=cols, fill_value=0)
    n = counts.sum(axis=1)
    rates = counts.div(n, axis=0)
    rates["episodes"] = n
    ok = episodes[episodes["success"].astype(bool) & np.isfinite(episodes["completion_time"].astype(float))]
    rates["completion_time"] = ok.groupby(keys)["completion_time"].mean().reindex(rates.index)
    rates.columns.name = None
    return rates.reset_index()


def over_seeds(per_seed: pd.DataFrame, columns: Sequence[str]) -> pd.DataFrame:
    """Mean and sample std (ddof=1) over seeds of each column; ``n_seeds`` counts the seeds.

    NaN entries (e.g. the completion time of a seed without a success) are left out of that
    column's mean and std; ``<col>_n`` says how many seeds it is over where that differs.
    """
    g = per_seed.groupby(GROUP, sort=False)
    out = pd.DataFrame({"n_seeds": g["seed"].nunique()})
    for col in columns:
        out[f"{col}_mean"] = g[col].mean()
        out[f"{col}_std"] = g[col].std(ddof=1)
        counted = g[col].count()
        if (counted != out["n_seeds"]).any():
            out[f"{col}_n"] = counted
    return out.reset_index()


# ---------------------------------------------------------------------------------------------
# Interquartile mean, stratified bootstrap, probability of improvement
# ---------------------------------------------------------------------------------------------


def iqm(values: np.ndarray | Strata) -> float:
    """Interquartile mean: mean of the middle 50 % (``int(n/4)`` cut from each end), as
    ``scipy.stats.trim_mean(x, 0.25)`` over all runs of all tasks."""
    x = _flat(values)
    if x.size == 0:
        return float("nan")
    return float(_iqm_rows(x[None, :])[0])


def _flat(values: np.ndarray | Strata) -> np.ndarray:
    if isinstance(values, np.ndarray):
        return values.astype(float).ravel()
    return np.concatenate([np.asarray(s, float).ravel() for s in values]) if len(values) else np.zeros(0)


def _iqm_rows(x: np.ndarray) -> np.ndarray:
    """IQM of each row of a (reps, n) array."""
    n = x.shape[1]
    k = int(0.25 * n)
    s = np.sort(x, axis=1)
    return s[:, k : n - k].mean(axis=1)


def _resample(strata: Strata, reps: int, rng: np.random.Generator) -> np.ndarray:
    """(reps, total runs): each replicate redraws every task's runs with replacement within
    that task (the stratified bootstrap), then lays the tasks side by side."""
    parts = []
    for s in strata:
        s = np.asarray(s, float)
        parts.append(s[rng.integers(0, len(s), size=(reps, len(s)))])
    return np.concatenate(parts, axis=1)


def _percentile_ci(boot: np.ndarray, level: float) -> tuple[float, float]:
    tail = 100 * (1 - level) / 2
    lo, hi = np.percentile(boot, [tail, 100 - tail])
    return float(lo), float(hi)


def iqm_ci(strata: Strata, reps: int = 50_000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """IQM of all runs and its percentile CI from a stratified bootstrap: (estimate, low, high)."""
    strata = [np.asarray(s, float) for s in strata if len(s)]
    if not strata:
        return (float("nan"),) * 3
    rng = np.random.default_rng(seed)
    boot = _iqm_rows(_resample(strata, reps, rng))
    return (iqm(strata), *_percentile_ci(boot, level))


def _poi_pairs(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + P(X = Y)/2 over all run pairs, for each replicate row: x (r, nx), y (r, ny)."""
    d = x[:, :, None] - y[:, None, :]
    return ((d > 0) + 0.5 * (d == 0)).mean(axis=(1, 2))


def probability_of_improvement(x: Strata, y: Strata) -> float:
    """P(X > Y): per task the fraction of (run of X, run of Y) pairs where X scores higher (ties
    count one half; the normalised Mann-Whitney U), then the mean over tasks. 0.5 when the two
    are identical; 1.0 when every run of X beats every run of Y."""
    if len(x) != len(y) or not len(x):
        raise ValueError("x and y need the same, non-zero number of tasks")
    per_task = [_poi_pairs(np.asarray(a, float)[None], np.asarray(b, float)[None])[0] for a, b in zip(x, y)]
    return float(np.mean(per_task))


def poi_ci(x: Strata, y: Strata, reps: int = 50_000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """P(X > Y) and its percentile CI; X's and Y's runs are resampled independently within each
    task (rliable's StratifiedIndependentBootstrap)."""
    point = probability_of_improvement(x, y)
    rng = np.random.default_rng(seed)
    per_task = []
    for a, b in zip(x, y):
        a, b = np.asarray(a, float), np.asarray(b, float)
        xa = a[rng.integers(0, len(a), size=(reps, len(a)))]
        yb = b[rng.integers(0, len(b), size=(reps, len(b)))]
        per_task.append(_poi_pairs(xa, yb))
    boot = np.mean(per_task, axis=0)
    return (point, *_percentile_ci(boot, level))
