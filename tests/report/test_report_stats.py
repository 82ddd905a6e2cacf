"""The statistics of the reports against hand-computed values (no store, no plotting)."""

import numpy as np
import pandas as pd
import pytest
import scipy.stats

from cgx.report import stats


def test_iqm_hand_computed():
    assert stats.iqm(np.arange(1, 9)) == pytest.approx(4.5)  # 8 values: drop 2 each end -> mean(3,4,5,6)
    # Ragged strata are pooled: [0,1,2,10,11,12,13,14] -> drop 2 each end -> mean(2,10,11,12)
    assert stats.iqm([np.array([0, 1, 2]), np.array([10, 11, 12, 13, 14])]) == pytest.approx(8.75)
    # Fewer than 4 values: nothing is trimmed
    assert stats.iqm(np.array([0.0, 1.0, 5.0])) == pytest.approx(2.0)


def test_iqm_matches_scipy_and_rliable():
    rng = np.random.default_rng(1)
    scores = rng.uniform(size=(7, 3))
    assert stats.iqm(scores) == pytest.approx(scipy.stats.trim_mean(scores, 0.25, axis=None))
    rl = pytest.importorskip("rliable.metrics")
    assert stats.iqm(list(scores.T)) == pytest.approx(rl.aggregate_iqm(scores))


def test_probability_of_improvement_hand_computed():
    # pairs (1,0)>, (1,2)<, (2,0)>, (2,2)= -> (1 + 0 + 1 + 0.5) / 4
    assert stats.probability_of_improvement([np.array([1, 2])], [np.array([0, 2])]) == pytest.approx(0.625)
    a = np.array([0.3, 0.5, 0.9])
    assert stats.probability_of_improvement([a], [a.copy()]) == 0.5
    assert stats.probability_of_improvement([a + 1], [a]) == 1.0
    assert stats.probability_of_improvement([a], [a + 1]) == 0.0
    # averaged over tasks: task 1 dominated (1.0), task 2 identical (0.5)
    assert stats.probability_of_improvement([a + 1, a], [a, a]) == pytest.approx(0.75)


def test_probability_of_improvement_matches_rliable():
    rl = pytest.importorskip("rliable.metrics")
    rng = np.random.default_rng(2)
    x = rng.integers(0, 5, size=(6, 2)) / 4  # ties on purpose
    y = rng.integers(0, 5, size=(5, 2)) / 4
    assert stats.probability_of_improvement(list(x.T), list(y.T)) == pytest.approx(rl.probability_of_improvement(x, y))


def test_bootstrap_is_stratified():
    # Task A all 0, task B all 1: a stratified resample always keeps n zeros and n ones, so the
    # IQM (middle half = half zeros, half ones) is exactly 0.5 in every replicate.
    n = 8
    est, lo, hi = stats.iqm_ci([np.zeros(n), np.ones(n)], reps=2000)
    assert (est, lo, hi) == (0.5, 0.5, 0.5)


def test_iqm_ci_contains_true_value_on_a_large_sample_and_narrows():
    # Per-seed success rates of 40-episode evaluations with p = 0.6: a symmetric distribution
    # around 0.6 (binomial, np(1-p) large), so its IQM is 0.6.
    rng = np.random.default_rng(3)
    big = [rng.binomial(40, 0.6, size=400) / 40 for _ in range(2)]
    est, lo, hi = stats.iqm_ci(big, reps=2000, seed=0)
    assert lo < 0.6 < hi
    assert lo <= est <= hi and hi - lo < 0.03
    small = [b[:10] for b in big]
    _, slo, shi = stats.iqm_ci(small, reps=2000, seed=0)
    assert shi - slo > 2 * (hi - lo)
    assert stats.iqm_ci(big, reps=500, seed=7) == stats.iqm_ci(big, reps=500, seed=7)  # repeatable


def test_poi_ci_identical_and_dominated():
    a = np.array([0.5, 0.6, 0.7, 0.8])
    est, lo, hi = stats.poi_ci([a, a], [a.copy(), a.copy()], reps=2000)
    assert est == 0.5 and lo < 0.5 < hi
    assert stats.poi_ci([a + 0.5], [a], reps=500) == (1.0, 1.0, 1.0)


def _episodes(rows):
    return pd.DataFrame(rows, columns=["task", "method", "variant", "seed", "outcome", "success", "completion_time"])


def test_seed_rates_then_mean_and_std_over_seeds():
    rows = []
    # seed 0: 3/4 success; seed 1: 1/4 success, 1 tipover, 2 timeouts
    for o in ["success", "success", "success", "timeout"]:
        rows.append(["box_push", "ppo", "", 0, o, o == "success", 4.0 if o == "success" else np.nan])
    for o in ["success", "tipover", "timeout", "timeout"]:
        rows.append(["box_push", "ppo", "", 1, o, o == "success", 6.0 if o == "success" else np.nan])
    per_seed = stats.seed_rates(_episodes(rows))
    assert list(per_seed["success"]) == [0.75, 0.25]
    assert list(per_seed["timeout"]) == [0.25, 0.5]
    assert list(per_seed["collision"]) == [0.0, 0.0]
    assert list(per_seed["completion_time"]) == [4.0, 6.0]
    agg = stats.over_seeds(per_seed, ["success", "timeout", "completion_time"]).iloc[0]
    assert agg["n_seeds"] == 2
    assert agg["success_mean"] == pytest.approx(0.5)
    assert agg["success_std"] == pytest.approx(np.std([0.75, 0.25], ddof=1))
    assert agg["completion_time_mean"] == pytest.approx(5.0)
    one = stats.over_seeds(per_seed[per_seed["seed"] == 0], ["success"]).iloc[0]
    assert one["success_mean"] == 0.75 and np.isnan(one["success_std"])  # one seed: std undefined


def test_curve_updates_keep_every_kth_and_the_last():
    from cgx.store.thin import curve_updates

    assert curve_updates(range(1, 11), 200).tolist() == list(range(1, 11))  # short runs: every update
    kept = curve_updates(range(1, 1201), 200)
    assert len(kept) == 200 and kept[0] == 6 and kept[-1] == 1200 and set(np.diff(kept)) == {6}
    odd = curve_updates(range(1, 1202), 200)  # k = 7: 171 multiples of 7, then the last update
    assert odd[-1] == 1201 and odd[-2] == 1197 and len(odd) == 172
