"""Paper-style figures (matplotlib Agg): time histories and metrics vs Ks3 (Figs. 7-16).

Sweep figures take a :class:`railvib_ros.analysis.study.SweepResult`; with several seeds the
metric curves are seed means. Bag figures show a recorded time history with the Ks3 changes
marked.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railvib_ros.analysis.report import metric_curve  # noqa: E402
from railvib_ros.analysis.study import SweepResult  # noqa: E402

__all__ = ['bag_time_history_figure', 'max_min_mean_figure', 'metric_figure', 'save_figure',
           'sweep_figures', 'time_history_figure']


def save_figure(figure: Any, path: Path, *, dpi: int = 110) -> Path:
    """Lay out, write (the directory made if needed) and close a figure; its path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    figure.savefig(path, dpi=dpi)
    plt.close(figure)
    return path


def _conditions(result: SweepResult, preset: str) -> list[str]:
    return list(dict.fromkeys(t.condition for t in result.tasks if t.preset == preset))


def time_history_figure(result: SweepResult, preset: str, path: Path) -> Path:
    """Hub acceleration of the report wheel for the smallest and largest Ks3, per condition:
    the whole run and the magnified excerpt (paper Figs. 7-12)."""
    study = result.study
    conditions = _conditions(result, preset)
    figure, axes = plt.subplots(len(conditions), 2, figsize=(11, 2.6 * len(conditions)),
                                squeeze=False)
    for row, condition in enumerate(conditions):
        task = next(t for t in result.tasks if t.preset == preset and t.condition == condition)
        order = np.argsort(task.ks3_n_per_m)
        picks = [order[0], order[-1]] if order.size > 1 else [order[0]]
        inside = (task.time_s >= study.excerpt_s[0]) & (task.time_s <= study.excerpt_s[1])
        for run in picks:
            label = f'Ks3 = {task.ks3_n_per_m[run]:.4g} N/m'
            axes[row, 0].plot(task.time_s, task.report_accel_m_per_s2[run], lw=0.4, label=label)
            axes[row, 1].plot(task.time_s[inside], task.report_accel_m_per_s2[run, inside],
                              lw=0.9, label=label)
        axes[row, 0].set_title(f'{condition}: entire run', fontsize=9)
        axes[row, 1].set_title(f'{condition}: {study.excerpt_s[0]:g}-{study.excerpt_s[1]:g} s',
                               fontsize=9)
        for axis in axes[row]:
            axis.set_xlabel('time (s)')
            axis.set_ylabel('hub accel (m/s²)')
            axis.grid(alpha=0.3)
        axes[row, 1].legend(fontsize=7)
    figure.suptitle(f'{preset}: {study.report_wheel} hub vertical acceleration', fontsize=10)
    return save_figure(figure, path)


def metric_figure(result: SweepResult, preset: str, metrics: Sequence[tuple[str, str]],
                  path: Path, *, title: str, wheel: str | None = None) -> Path:
    """One panel per metric, one curve per condition, metric vs Ks3 (seed means)."""
    wheel = wheel or result.study.report_wheel
    figure, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.4),
                                squeeze=False)
    for axis, (metric, label) in zip(axes[0], metrics):
        for condition in _conditions(result, preset):
            ks3, values = metric_curve(result.rows, preset=preset, condition=condition,
                                       metric=metric, wheel=wheel)
            axis.plot(ks3, values, 'o-', ms=3, label=condition)
        axis.set_xlabel('Ks3 (N/m)')
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7)
    figure.suptitle(f'{preset}: {title}', fontsize=10)
    return save_figure(figure, path)


def max_min_mean_figure(result: SweepResult, preset: str, path: Path) -> Path:
    """Max, min and mean hub acceleration vs Ks3, one row per condition (Figs. 15-16)."""
    wheel = result.study.report_wheel
    conditions = _conditions(result, preset)
    figure, axes = plt.subplots(len(conditions), 3, figsize=(12, 2.6 * len(conditions)),
                                squeeze=False)
    names = (('accel_max_m_per_s2', 'max (m/s²)'), ('accel_min_m_per_s2', 'min (m/s²)'),
             ('accel_mean_m_per_s2', 'mean (m/s²)'))
    for row, condition in enumerate(conditions):
        for column, (metric, label) in enumerate(names):
            ks3, values = metric_curve(result.rows, preset=preset, condition=condition,
                                       metric=metric, wheel=wheel)
            axis = axes[row, column]
            axis.plot(ks3, values, 'o-', ms=3)
            axis.set_title(f'{condition}: {label}', fontsize=9)
            axis.set_xlabel('Ks3 (N/m)')
            axis.grid(alpha=0.3)
    figure.suptitle(f'{preset}: {wheel} hub acceleration max / min / mean', fontsize=10)
    return save_figure(figure, path)


def sweep_figures(result: SweepResult, directory: Path) -> dict[str, list[Path]]:
    """Write every sweep figure for every preset into ``directory``; preset -> paths."""
    written: dict[str, list[Path]] = {}
    presets = list(dict.fromkeys(t.preset for t in result.tasks))
    for preset in presets:
        paths = [
            time_history_figure(result, preset, directory / f'{preset}_time_history.png'),
            metric_figure(result, preset, [('fluctuation_coefficient', 'fluctuation coeff. (-)')],
                          directory / f'{preset}_fluctuation_vs_ks3.png',
                          title='fluctuation coefficient (Fig. 13)'),
            metric_figure(result, preset, [('accel_range_m_per_s2', 'range (m/s²)')],
                          directory / f'{preset}_range_vs_ks3.png',
                          title='acceleration range (Fig. 14)'),
            max_min_mean_figure(result, preset, directory / f'{preset}_max_min_mean_vs_ks3.png'),
            metric_figure(result, preset,
                          [('sperling_wz_car_floor_centre', 'Sperling Wz (centre)'),
                           ('iso2631_awk_m_per_s2_car_floor_centre', 'ISO 2631 a_wk (m/s²)')],
                          directory / f'{preset}_comfort_vs_ks3.png',
                          title='car floor ride comfort'),
            metric_figure(result, preset, [('unloading_ratio', 'ΔP/P0 (-)'),
                                           ('dynamic_load_factor', 'max P / P0 (-)')],
                          directory / f'{preset}_unloading_vs_ks3.png',
                          title='wheel unloading and dynamic load'),
        ]
        written[preset] = paths
    return written


def bag_time_history_figure(time_s: np.ndarray, accel_m_per_s2: np.ndarray,
                            force_n: np.ndarray, change_times_s: Sequence[float],
                            stiffness_n_per_m: np.ndarray, path: Path, *,
                            wheel_names: Sequence[str], title: str,
                            under_sampled: np.ndarray | None = None) -> Path:
    """Hub accelerations and contact forces of a recorded run, Ks3 changes as dashed lines,
    the steps flagged ``under_sampled`` shaded."""
    figure, axes = plt.subplots(3, 1, figsize=(11, 7.5), sharex=True)
    for index, name in enumerate(wheel_names):
        axes[0].plot(time_s, accel_m_per_s2[:, index], lw=0.4, label=name)
        axes[1].plot(time_s, force_n[:, index] / 1e3, lw=0.4, label=name)
    axes[2].step(time_s, stiffness_n_per_m, where='post')
    flagged = np.zeros(len(time_s), bool) if under_sampled is None else under_sampled
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flagged.astype(int), [0]])))
    for axis in axes:
        for change in change_times_s:
            axis.axvline(change, color='k', ls='--', lw=0.8)
        for number, (start, stop) in enumerate(zip(edges[::2], edges[1::2])):
            axis.axvspan(time_s[start], time_s[stop - 1], color='tab:red', alpha=0.12, lw=0,
                         label='under-sampled' if number == 0 and axis is axes[1] else None)
        axis.grid(alpha=0.3)
    if edges.size:
        axes[1].legend(fontsize=6, loc='upper right')
    axes[0].set_ylabel('hub accel (m/s²)')
    axes[1].set_ylabel('contact force (kN)')
    axes[2].set_ylabel('Ks3 (N/m)')
    axes[2].set_xlabel('sim time (s)')
    axes[0].legend(fontsize=6, ncol=4)
    figure.suptitle(title, fontsize=10)
    return save_figure(figure, path)
