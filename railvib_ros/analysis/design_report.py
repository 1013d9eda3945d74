"""Figures and the markdown report of a design study, from its tidy table (no ROS)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railvib_ros.analysis.design import DesignDefinition, METRICS, summarise  # noqa: E402
from railvib_ros.analysis.figures import save_figure  # noqa: E402
from railvib_ros.analysis.report import write_markdown  # noqa: E402
from railvib_ros.analysis.statistics import minimising_interval  # noqa: E402
from railvib_ros.model.assembly import static_equilibrium  # noqa: E402
from railvib_ros.model.parameters import VehicleParameters  # noqa: E402

__all__ = ['band_figure', 'map_figure', 'METRIC_LABELS', 'write_design_report']

METRIC_LABELS = {
    'hub_accel_rms_m_per_s2': 'hub acceleration RMS (m/s²)',
    'hub_accel_peak_m_per_s2': 'hub acceleration peak (m/s²)',
    'dynamic_load_factor': 'dynamic load factor max P/P0',
    'unloading_ratio': 'unloading ΔP/P0',
    'contact_loss_time_s': 'contact-loss time, linear law (s)',
    'floor_awk_m_per_s2': 'car floor ISO 2631 a_wk (m/s²)',
    'floor_sperling_wz': 'car floor Sperling Wz',
}
_BAND_METRICS = ('hub_accel_rms_m_per_s2', 'hub_accel_peak_m_per_s2', 'dynamic_load_factor',
                 'unloading_ratio', 'floor_awk_m_per_s2', 'floor_sperling_wz')


def _reference_cs3(design: DesignDefinition) -> float:
    """The Cs3 the Ks3 curves are drawn at: the grid's middle value."""
    return design.cs3_n_s_per_m[len(design.cs3_n_s_per_m) // 2]


def band_figure(rows: Sequence[dict[str, Any]], design: DesignDefinition, excitation: str,
                track_support: str, path: Path) -> Path:
    """Each metric against Ks3 at the reference Cs3 on one excitation and track support: the
    seed mean per speed, the seeds' interval as a band, the confidence interval of the mean as
    error bars."""
    cs3 = _reference_cs3(design)
    figure, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
    for axis, metric in zip(axes.ravel(), _BAND_METRICS):
        for speed in design.speeds_m_per_s:
            s = summarise(rows, metric, excitation=excitation, track_support=track_support,
                          speed_m_per_s=speed, cs3_n_s_per_m=cs3, confidence=design.confidence)
            line, = axis.plot(s.ks3_n_per_m, s.mean, marker='o', ms=3,
                              label=f'{speed * 3.6:.0f} km/h')
            axis.fill_between(s.ks3_n_per_m, s.seeds_low, s.seeds_high, alpha=0.2,
                              color=line.get_color())
            axis.errorbar(s.ks3_n_per_m, s.mean, yerr=[s.mean - s.mean_low,
                                                       s.mean_high - s.mean],
                          fmt='none', ecolor=line.get_color(), capsize=2, lw=0.8)
        axis.set_xscale('log')
        axis.set_title(METRIC_LABELS[metric], fontsize=9)
        axis.grid(alpha=0.3)
    for axis in axes[-1]:
        axis.set_xlabel('Ks3 (N/m)')
    axes[0, 0].legend(fontsize=8)
    figure.suptitle(f'{excitation} on {track_support}, Cs3 = {cs3:g} N·s/m: mean of '
                    f'{design.seed_count} seeds, band {100 * design.confidence:.0f} % of the '
                    f'seeds, bars {100 * design.confidence:.0f} % confidence of the mean',
                    fontsize=10)
    return save_figure(figure, path, dpi=100)


def map_figure(rows: Sequence[dict[str, Any]], design: DesignDefinition, metric: str,
               path: Path) -> Path:
    """The seed mean of ``metric`` over Ks3 × Cs3, one panel per excitation (columns) and
    track support (rows), fastest speed."""
    speed = max(design.speeds_m_per_s)
    count, supports = len(design.excitations), len(design.track_supports)
    figure, axes = plt.subplots(supports, count, figsize=(3.2 * count, 3.4 * supports),
                                squeeze=False)
    panels = [(axis, excitation, support)
              for row, support in zip(axes, design.track_supports)
              for axis, excitation in zip(row, design.excitations)]
    for axis, excitation, support in panels:
        means = np.array([summarise(rows, metric, excitation=excitation, track_support=support,
                                    speed_m_per_s=speed, cs3_n_s_per_m=cs3,
                                    confidence=design.confidence).mean
                          for cs3 in design.cs3_n_s_per_m])
        image = axis.pcolormesh(design.ks3_n_per_m, design.cs3_n_s_per_m, means,
                                shading='nearest', cmap='viridis')
        best = np.unravel_index(np.argmin(means), means.shape)
        axis.plot(design.ks3_n_per_m[best[1]], design.cs3_n_s_per_m[best[0]], 'r*', ms=10)
        axis.set_xscale('log')
        axis.set_yscale('log')
        axis.set_title(f'{excitation} on {support}', fontsize=8)
        axis.set_xlabel('Ks3 (N/m)')
        figure.colorbar(image, ax=axis)
    for row in axes:
        row[0].set_ylabel('Cs3 (N·s/m)')
    figure.suptitle(f'{METRIC_LABELS[metric]} at {speed * 3.6:.0f} km/h (seed mean; * the '
                    'lowest)', fontsize=10)
    return save_figure(figure, path, dpi=100)


def _layer_compression_m(params: VehicleParameters, ks3_n_per_m: float) -> float:
    equilibrium = static_equilibrium(params.with_elastic_layer(stiffness_n_per_m=ks3_n_per_m))
    return equilibrium.element_compression_m['elastic_layer_axle1_left']


def _set_text(ks3: np.ndarray, kept: np.ndarray) -> str:
    """The kept Ks3 as a range when they are neighbours on the grid, else listed."""
    indices = np.flatnonzero(kept)
    if indices.size == 1:
        return f'{ks3[indices[0]]:.3g}'
    if np.all(np.diff(indices) == 1):
        return f'{ks3[indices[0]]:.3g}-{ks3[indices[-1]]:.3g}'
    return ', '.join(f'{ks3[i]:.3g}' for i in indices)


def write_design_report(path: Path, rows: Sequence[dict[str, Any]], design: DesignDefinition,
                        *, params: VehicleParameters, figures: Sequence[Path], table: Path,
                        command: str, elapsed_s: float) -> Path:
    """The report: what ran, then per excitation, track support and speed the Ks3 that
    minimise each metric (at the reference Cs3), whether that is distinguishable from the seed
    scatter, and the best (Ks3, Cs3) of the hub RMS."""
    cs3 = _reference_cs3(design)
    percent = f'{100 * design.confidence:.0f} %'
    lines = [
        '# Elastic-layer design study', '',
        f'Generated by `{command}` (railvib_ros.analysis.design); do not edit by hand. Every '
        f'run is a row of [{table.name}]({os.path.relpath(table, path.parent)}).', '',
        '## What was run', '',
        f'- Vehicle preset `{design.vehicle_preset}`, {design.contact_model} contact, exact '
        'integration, '
        f'{design.duration_s:g} s per run at a {design.output_step_s:g} s output step; '
        'metrics from when the rear axle has left the profile\'s fade-in.',
        f'- Ks3: {len(design.ks3_n_per_m)} values {design.ks3_n_per_m[0]:.3g}-'
        f'{design.ks3_n_per_m[-1]:.3g} N/m (log-spaced); Cs3: '
        f'{", ".join(f"{v:g}" for v in design.cs3_n_s_per_m)} N·s/m; speeds '
        f'{", ".join(f"{v:g}" for v in design.speeds_m_per_s)} m/s; excitations '
        f'{", ".join(design.excitations)}; track supports {", ".join(design.track_supports)} '
        f'(docs/model.md, "Track supports"); {design.seed_count} seeds per point: '
        f'{len(rows)} runs in {elapsed_s:.0f} s.',
        '- Per run the worst of the 8 wheels (the car floor above the car centre for the '
        'comfort metrics). ' + ('Contact loss is the time the linear law\'s force is ≤ 0: the '
                                'contact itself is not released (linear contact).'
                                if design.contact_model == 'linear' else
                                'Contact loss is the time the Hertz contact is open.'),
        f'- "Not worse": a Ks3 whose paired seed differences to the best Ks3 have a {percent} '
        'confidence interval reaching 0 (seed s is the same track under every Ks3). The '
        'minimum is *distinguishable* when some Ks3 of the grid is worse than that, '
        '*interior* when the best Ks3 is not at an end of the grid.',
        '- Static compression of the elastic layer under the vehicle\'s weight (a soft layer '
        'is not a wheel one can build: resilient wheels of 50-200 MN/m compress ~0.4-1.5 mm): '
        + ', '.join(f'{k:.3g} N/m → {1e3 * _layer_compression_m(params, k):.3g} mm'
                    for k in design.ks3_n_per_m) + '.', '']
    for excitation, support in ((e, s) for e in design.excitations
                                for s in design.track_supports):
        lines += [f'## {excitation} on {support}', '',
                  f'At Cs3 = {cs3:g} N·s/m. Best Ks3 (N/m) / Ks3 not worse than it / verdict:', '',
                  '| metric | ' + ' | '.join(f'{v * 3.6:.0f} km/h' for v in design.speeds_m_per_s)
                  + ' |', '|---|' + '---|' * len(design.speeds_m_per_s)]
        for metric in METRICS:
            cells = []
            for speed in design.speeds_m_per_s:
                summary = summarise(rows, metric, excitation=excitation, track_support=support,
                                    speed_m_per_s=speed, cs3_n_s_per_m=cs3,
                                    confidence=design.confidence)
                if np.all(summary.values == summary.values[0, 0]):
                    cells.append(f'{summary.values[0, 0]:.3g} everywhere: no minimum')
                    continue
                found = minimising_interval(summary, design.confidence)
                verdict = ('distinguishable' if found.distinguishable else 'within the scatter')
                verdict += ', interior' if found.interior else ', at the grid end'
                best = int(np.argmin(summary.mean))
                cells.append(f'{found.best_ks3_n_per_m:.3g} ({summary.mean[best]:.4g}) / '
                             f'{_set_text(summary.ks3_n_per_m, ~found.worse)} / {verdict}')
            lines.append(f'| {METRIC_LABELS[metric]} | ' + ' | '.join(cells) + ' |')
        speed = max(design.speeds_m_per_s)
        means = {(k, c): summarise(rows, 'hub_accel_rms_m_per_s2', excitation=excitation,
                                   track_support=support, speed_m_per_s=speed,
                                   cs3_n_s_per_m=c, confidence=design.confidence).mean[i]
                 for c in design.cs3_n_s_per_m for i, k in enumerate(design.ks3_n_per_m)}
        (k_best, c_best), value = min(means.items(), key=lambda item: item[1])
        lines += ['', f'Lowest hub-acceleration RMS over Ks3 × Cs3 at {speed * 3.6:.0f} km/h: '
                  f'{value:.4g} m/s² at Ks3 {k_best:.3g} N/m, Cs3 {c_best:g} N·s/m.', '']
    lines += ['## Figures', '']
    for figure in figures:
        lines.append(f'![{figure.stem}]({os.path.relpath(figure, path.parent)})')
    return write_markdown(path, lines)
