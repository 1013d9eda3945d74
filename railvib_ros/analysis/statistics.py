"""Statistics over the seeds of a grid study (no ROS).

Seed s is the same synthesised track under every Ks3 of a grid point, so the seeds are
paired. Per Ks3 (:func:`paired_summary`): the mean, the seeds' central interval (the
``confidence`` central fraction, e.g. 5-95 %) and the confidence interval of the mean (Student
t). Which Ks3 minimises a metric (:func:`minimising_interval`): the Ks3 of the lowest mean, and
every Ks3 whose mean exceeds it by no more than the scatter explains — tested on the paired
differences: a Ks3 is worse when the confidence interval of its mean difference to the best
lies above 0. The minimum is distinguishable from the scatter when some Ks3 of the grid is
worse.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.stats

__all__ = ['minimising_interval', 'MinimisingInterval', 'paired_summary', 'PointSummary']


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


def minimising_interval(summary: PointSummary, confidence: float) -> MinimisingInterval:
    """The Ks3 that minimise the metric of ``summary``, tested on paired seed differences."""
    best = int(np.argmin(summary.mean))
    differences = summary.values - summary.values[best]           # (k, seeds), paired
    low = differences.mean(axis=1) - _t_half_width(differences, confidence)
    worse = low > 0.0
    worse[best] = False
    kept = summary.ks3_n_per_m[~worse]
    return MinimisingInterval(
        best_ks3_n_per_m=float(summary.ks3_n_per_m[best]),
        low_ks3_n_per_m=float(kept.min()), high_ks3_n_per_m=float(kept.max()), worse=worse,
        distinguishable=bool(worse.any()), interior=0 < best < summary.ks3_n_per_m.size - 1)
