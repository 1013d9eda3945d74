"""Statistics over the seeds of a grid study (no ROS).

Seed s is the same synthesised track under every Ks3 of a grid point, so the seeds are
paired. Per Ks3 (:func:`paired_summary`): the mean, the seeds' central interval (the
``confidence`` central fraction, e.g. 5-95 %) and the confidence interval of the mean (Student
t). Which Ks3 minimises a metric (:func:`minimising_interval`): the Ks3 of the lowest mean, and
every Ks3 not *worse* than it. Worse is tested on the paired differences to the best: a
one-sided paired t-test that the mean difference exceeds ``equal_within`` × the best mean (a
smaller effect is practically equal, whatever the scatter), at the level 1 − ``confidence``,
Holm-corrected over the k − 1 comparisons (the best is picked from the grid, so k − 1 tests
are made; Holm 1979, "A simple sequentially rejective multiple test procedure", Scand. J.
Statist. 6, 65-70). The minimum is distinguishable when some Ks3 of the grid is worse.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.stats

__all__ = ['holm_rejections', 'minimising_interval', 'MinimisingInterval',
           'paired_exceedance_p', 'paired_summary', 'PointSummary']


@dataclass(frozen=True)
class PointSummary:
    """A metric over the seeds at each Ks3 of one grid point.

    Attributes:
        ks3_n_per_m: (k,) the grid.
        values: (k, seeds) the metric per Ks3 and seed (seeds in the same order at every Ks3).
        mean, seeds_low, seeds_high, mean_low, mean_high: (k,) the mean, the seeds' central
            interval and the confidence interval of the mean.
    """

    ks3_n_per_m: np.ndarray
    values: np.ndarray
    mean: np.ndarray
    seeds_low: np.ndarray
    seeds_high: np.ndarray
    mean_low: np.ndarray
    mean_high: np.ndarray


def _t_half_width(values: np.ndarray, confidence: float, axis: int = -1) -> np.ndarray:
    count = values.shape[axis]
    if count < 2:
        return np.full(np.delete(values.shape, axis), np.inf)
    spread = np.std(values, axis=axis, ddof=1) / math.sqrt(count)
    return scipy.stats.t.ppf(0.5 + confidence / 2, count - 1) * spread


def paired_summary(ks3_n_per_m: np.ndarray, values: np.ndarray,
                   confidence: float) -> PointSummary:
    """The :class:`PointSummary` of ``values`` (k, seeds): seed s is the same input at
    every Ks3."""
    ks3 = np.asarray(ks3_n_per_m, dtype=float)
    tail = 50.0 * (1.0 - confidence)
    half = _t_half_width(values, confidence)
    mean = values.mean(axis=1)
    return PointSummary(ks3_n_per_m=ks3, values=values, mean=mean,
                        seeds_low=np.percentile(values, tail, axis=1),
                        seeds_high=np.percentile(values, 100.0 - tail, axis=1),
                        mean_low=mean - half, mean_high=mean + half)


@dataclass(frozen=True)
class MinimisingInterval:
    """Which Ks3 minimise a metric, and how sure (see the module docstring).

    Attributes:
        best_ks3_n_per_m: the Ks3 of the lowest mean.
        low_ks3_n_per_m, high_ks3_n_per_m: the range of the Ks3 not worse than the best.
        worse: (k,) True where a Ks3 is worse than the best beyond the scatter.
        distinguishable: some Ks3 of the grid is worse.
        interior: the best Ks3 is not at an end of the grid.
    """

    best_ks3_n_per_m: float
    low_ks3_n_per_m: float
    high_ks3_n_per_m: float
    worse: np.ndarray
    distinguishable: bool
    interior: bool


def paired_exceedance_p(differences: np.ndarray, margin: float) -> np.ndarray:
    """One-sided p-values (k,) of the paired t-test that the mean of each row of
    ``differences`` (k, seeds) exceeds ``margin``: scipy's ``ttest_1samp``, with rows of no
    scatter (where the t statistic is undefined) decided exactly: 0 where they exceed it, 1
    where not."""
    excess = np.asarray(differences, dtype=float) - margin
    if excess.shape[1] < 2:
        return np.ones(excess.shape[0])
    flat = np.ptp(excess, axis=1) <= 1e-12 * np.maximum(np.abs(excess).max(axis=1), 1e-300)
    p = np.where(excess.mean(axis=1) > 0, 0.0, 1.0)
    if not flat.all():
        p[~flat] = scipy.stats.ttest_1samp(excess[~flat], 0.0, axis=1,
                                           alternative='greater').pvalue
    return p


def holm_rejections(p_values: np.ndarray, alpha: float) -> np.ndarray:
    """Which hypotheses Holm's step-down procedure rejects at family-wise level ``alpha``:
    the sorted p_(1) ≤ … ≤ p_(m) are rejected while p_(i) ≤ alpha / (m − i + 1)."""
    p = np.asarray(p_values, dtype=float)
    rejected = np.zeros(p.size, dtype=bool)
    for rank, index in enumerate(np.argsort(p, kind='stable')):
        if not p[index] <= alpha / (p.size - rank):
            break
        rejected[index] = True
    return rejected


def minimising_interval(summary: PointSummary, confidence: float, *,
                        equal_within: float = 0.0) -> MinimisingInterval:
    """The Ks3 that minimise the metric of ``summary``: a Ks3 is worse than the best when its
    paired seed differences exceed ``equal_within`` × |best mean| (see the module docstring:
    one-sided paired t-tests at level 1 − ``confidence``, Holm-corrected)."""
    best = int(np.argmin(summary.mean))
    differences = summary.values - summary.values[best]           # (k, seeds), paired
    others = np.arange(summary.mean.size) != best
    worse = np.zeros(summary.mean.size, dtype=bool)
    worse[others] = holm_rejections(
        paired_exceedance_p(differences[others], equal_within * abs(summary.mean[best])),
        1.0 - confidence)
    kept = summary.ks3_n_per_m[~worse]
    return MinimisingInterval(
        best_ks3_n_per_m=float(summary.ks3_n_per_m[best]),
        low_ks3_n_per_m=float(kept.min()), high_ks3_n_per_m=float(kept.max()), worse=worse,
        distinguishable=bool(worse.any()), interior=0 < best < summary.ks3_n_per_m.size - 1)
