"""railvib_ros.analysis.statistics against scipy and Holm's procedure as he defines it."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from railvib_ros.analysis.statistics import (
    holm_rejections, minimising_interval, paired_exceedance_p, paired_summary)


@pytest.mark.parametrize('margin', [0.0, 0.3])
def test_the_paired_test_is_scipys(margin):
    rng = np.random.default_rng(7)
    best = rng.normal(5.0, 1.0, 8)
    others = best + rng.normal(0.4, 0.5, (6, 8))
    p = paired_exceedance_p(others - best, margin)
    if margin == 0.0:   # the paired t-test of scipy, one-sided
        want = scipy.stats.ttest_rel(others, np.tile(best, (6, 1)), axis=1,
                                     alternative='greater').pvalue
    else:
        want = scipy.stats.ttest_1samp(others - best - margin, 0.0, axis=1,
                                       alternative='greater').pvalue
    np.testing.assert_allclose(p, want, rtol=1e-10)


def test_a_difference_without_scatter_is_decided_exactly():
    differences = np.array([[0.2] * 4, [0.0] * 4, [-0.1] * 4])
    np.testing.assert_array_equal(paired_exceedance_p(differences, 0.1), [0.0, 1.0, 1.0])


def _holm_by_adjusted_p(p: np.ndarray, alpha: float) -> np.ndarray:
    # Holm's adjusted p-values: p~_(i) = max over j <= i of min(1, (m - j + 1) p_(j))
    order = np.argsort(p, kind='stable')
    scaled = np.minimum(1.0, (p.size - np.arange(p.size)) * p[order])
    adjusted = np.empty(p.size)
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted <= alpha


def test_holm_rejects_what_his_adjusted_p_values_reject():
    # p = 0.005, 0.01, 0.03, 0.04 at 0.05: 0.005 <= 0.05/4, 0.01 <= 0.05/3, 0.03 > 0.05/2: stop
    np.testing.assert_array_equal(holm_rejections(np.array([0.01, 0.04, 0.03, 0.005]), 0.05),
                                  [True, False, False, True])
    rng = np.random.default_rng(11)
    for _ in range(500):
        p = rng.uniform(0, 0.2, rng.integers(1, 12)) ** 2
        np.testing.assert_array_equal(holm_rejections(p, 0.1), _holm_by_adjusted_p(p, 0.1))


def test_picking_the_best_of_a_grid_is_corrected():
    # eight Ks3 each a little worse than the best, p-values 0.02-0.09 one by one: every one
    # below 0.1 alone, none below 0.1/8 (Holm's first threshold)
    ks3 = np.geomspace(1e7, 1e10, 9)
    rng = np.random.default_rng(5)
    best = rng.normal(1.0, 0.1, 10)
    values = [best]
    for target_p in np.linspace(0.02, 0.09, 8):
        noise = rng.normal(0.0, 1.0, 10)
        noise = (noise - noise.mean()) / noise.std(ddof=1)   # t = shift·√10 exactly
        shift = scipy.stats.t.isf(target_p, 9) / np.sqrt(10)
        values.append(best + 0.01 * (noise + shift))
    summary = paired_summary(ks3, np.array(values), 0.9)
    p = paired_exceedance_p(summary.values[1:] - summary.values[0], 0.0)
    np.testing.assert_allclose(p, np.linspace(0.02, 0.09, 8), rtol=1e-9)
    found = minimising_interval(summary, 0.9)
    assert found.best_ks3_n_per_m == ks3[0] and not found.distinguishable


def test_an_effect_below_the_practical_threshold_is_equal():
    # every seed 1 % worse at the second Ks3 and 10 % worse at the third: certain, but with
    # a 5 % threshold only the third is worse
    seeds = np.random.default_rng(3).normal(2.0, 0.2, 8)
    values = seeds[None, :] * np.array([1.0, 1.01, 1.10])[:, None]
    summary = paired_summary(np.array([1e7, 1e8, 1e9]), values, 0.9)
    assert minimising_interval(summary, 0.9).worse.tolist() == [False, True, True]
    assert minimising_interval(summary, 0.9, equal_within=0.05).worse.tolist() == [
        False, False, True]
