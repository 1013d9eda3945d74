"""Figures and the markdown report of a design study, from its tidy table (no ROS)."""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railvib_ros.analysis.design import DesignDefinition, METRICS, summarise  # noqa: E402
from railvib_ros.analysis.figures import save_figure  # noqa: E402
from railvib_ros.analysis.report import write_markdown  # noqa: E402
from railvib_ros.analysis.statistics import minimising_interval, PointSummary  # noqa: E402
from railvib_ros.model.assembly import static_equilibrium  # noqa: E402
from railvib_ros.model.parameters import VehicleParameters  # noqa: E402

__all__ = ['band_figure', 'feasible_ks3', 'map_figure', 'METRIC_LABELS', 'pareto_figure',
           'recommendation', 'Recommendation', 'write_design_report']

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


def feasible_ks3(params: VehicleParameters, design: DesignDefinition) -> np.ndarray:
    """(k,) True where the grid's Ks3 is a wheel one can build: its layer compresses at most
    ``max_layer_compression_m`` under the static load."""
    return np.array([_layer_compression_m(params, k) <= design.max_layer_compression_m
                     for k in design.ks3_n_per_m])


@dataclass(frozen=True)
class Recommendation:
    """The feasible Ks3 that minimise the hub acceleration RMS on one excitation, track
    support and speed (at the reference Cs3), and what they trade against the rigid wheel (the
    grid's stiffest Ks3): relative changes of the seed means at the best feasible Ks3."""

    low_ks3_n_per_m: float
    high_ks3_n_per_m: float
    best_ks3_n_per_m: float
    best_cs3_n_s_per_m: float     # the Cs3 of the lowest hub RMS at the best Ks3
    hub_rms_change: float         # e.g. -0.3: 30 % lower than on the rigid wheel
    load_factor_change: float     # of the dynamic load factor max P/P0
    comfort_change: float         # of the car floor a_wk (> 0: worse)
    comfort_m_per_s2: float       # the car floor a_wk at the best Ks3


def recommendation(rows: Sequence[dict[str, Any]], design: DesignDefinition, feasible: np.ndarray,
                   *, excitation: str, track_support: str,
                   speed_m_per_s: float) -> Recommendation:
    """The :class:`Recommendation` of one excitation, track support and speed."""
    cs3 = _reference_cs3(design)

    def means(metric: str, cs3_n_s_per_m: float = cs3) -> np.ndarray:
        return summarise(rows, metric, excitation=excitation, track_support=track_support,
                         speed_m_per_s=speed_m_per_s, cs3_n_s_per_m=cs3_n_s_per_m,
                         confidence=design.confidence).mean

    hub = summarise(rows, 'hub_accel_rms_m_per_s2', excitation=excitation,
                    track_support=track_support, speed_m_per_s=speed_m_per_s,
                    cs3_n_s_per_m=cs3, confidence=design.confidence)
    inside = PointSummary(**{field.name: getattr(hub, field.name)[feasible]
                             for field in dataclasses.fields(PointSummary)})
    found = minimising_interval(inside, design.confidence,
                                equal_within=design.equal_within_fraction)
    best = int(np.flatnonzero(hub.ks3_n_per_m == found.best_ks3_n_per_m)[0])
    cs3_best = min(design.cs3_n_s_per_m,
                   key=lambda c: means('hub_accel_rms_m_per_s2', c)[best])

    def change(metric: str) -> float:
        values = means(metric)
        return float(values[best] / values[-1] - 1.0)

    return Recommendation(
        low_ks3_n_per_m=found.low_ks3_n_per_m, high_ks3_n_per_m=found.high_ks3_n_per_m,
        best_ks3_n_per_m=found.best_ks3_n_per_m, best_cs3_n_s_per_m=float(cs3_best),
        hub_rms_change=change('hub_accel_rms_m_per_s2'),
        load_factor_change=change('dynamic_load_factor'),
        comfort_change=change('floor_awk_m_per_s2'),
        comfort_m_per_s2=float(means('floor_awk_m_per_s2')[best]))


def pareto_figure(rows: Sequence[dict[str, Any]], design: DesignDefinition,
                  feasible: np.ndarray, path: Path) -> Path:
    """Hub acceleration RMS against car floor a_wk over Ks3 (seed means, reference Cs3,
    fastest speed), a panel per excitation, a line per track support: the feasible Ks3 filled,
    the others open, the Pareto front of the feasible ones (none better in both) drawn."""
    cs3, speed = _reference_cs3(design), max(design.speeds_m_per_s)
    figure, axes = plt.subplots(1, len(design.excitations),
                                figsize=(3.4 * len(design.excitations), 3.6), squeeze=False)
    for axis, excitation in zip(axes[0], design.excitations):
        for support in design.track_supports:
            hub, comfort = (summarise(rows, metric, excitation=excitation, track_support=support,
                                      speed_m_per_s=speed, cs3_n_s_per_m=cs3,
                                      confidence=design.confidence).mean
                            for metric in ('hub_accel_rms_m_per_s2', 'floor_awk_m_per_s2'))
            front = [i for i in np.flatnonzero(feasible) if not any(
                hub[j] <= hub[i] and comfort[j] <= comfort[i] and (hub[j], comfort[j]) != (
                    hub[i], comfort[i]) for j in np.flatnonzero(feasible))]
            front.sort(key=lambda i: hub[i])
            line, = axis.plot(hub[front], comfort[front], '-', lw=1.2,
                              label=f'{support}: front')
            axis.plot(hub[feasible], comfort[feasible], 'o', ms=4, color=line.get_color())
            axis.plot(hub[~feasible], comfort[~feasible], 'o', ms=4, mfc='none',
                      color=line.get_color())
            for index in front:
                axis.annotate(f'{design.ks3_n_per_m[index]:.2g}', (hub[index], comfort[index]),
                              fontsize=6, xytext=(3, 3), textcoords='offset points')
        axis.set_title(excitation, fontsize=8)
        axis.set_xlabel('hub acceleration RMS (m/s²)', fontsize=8)
        axis.grid(alpha=0.3)
    axes[0, 0].set_ylabel('car floor a_wk (m/s²)', fontsize=8)
    axes[0, 0].legend(fontsize=7)
    figure.suptitle(f'Trade-off over Ks3 at {speed * 3.6:.0f} km/h, Cs3 = {cs3:g} N·s/m (seed '
                    'means; filled: buildable, open: too soft; labels: Ks3 N/m on the front)',
                    fontsize=9)
    return save_figure(figure, path, dpi=100)


def _set_text(ks3: np.ndarray, kept: np.ndarray) -> str:
    """The kept Ks3 as a range when they are neighbours on the grid, else listed."""
    indices = np.flatnonzero(kept)
    if indices.size == 1:
        return f'{ks3[indices[0]]:.3g}'
    if np.all(np.diff(indices) == 1):
        return f'{ks3[indices[0]]:.3g}-{ks3[indices[-1]]:.3g}'
    return ', '.join(f'{ks3[i]:.3g}' for i in indices)


def _advice_text(advice: Recommendation, *, rigid_ks3_n_per_m: float, equal: str) -> str:
    """One cell of the recommendations: the Ks3 range, the Cs3, what it buys and costs."""
    if advice.high_ks3_n_per_m == rigid_ks3_n_per_m:
        if advice.low_ks3_n_per_m == rigid_ks3_n_per_m:
            return f'the rigid wheel: no buildable Ks3 within {equal} of it in hub RMS'
        return (f'any Ks3 {advice.low_ks3_n_per_m:.3g}-{rigid_ks3_n_per_m:.3g} N/m: within '
                f'{equal} of each other and of the rigid wheel, no gain')
    span = (f'{advice.low_ks3_n_per_m:.3g}' if advice.low_ks3_n_per_m
            == advice.high_ks3_n_per_m else
            f'{advice.low_ks3_n_per_m:.3g}-{advice.high_ks3_n_per_m:.3g}')
    return (f'Ks3 {span} N/m, Cs3 {advice.best_cs3_n_s_per_m:g}: hub RMS '
            f'{100 * advice.hub_rms_change:+.0f} %, P/P0 max '
            f'{100 * advice.load_factor_change:+.1f} %; a_wk {100 * advice.comfort_change:+.1f} % '
            f'({advice.comfort_m_per_s2:.2g} m/s²)')


def write_design_report(path: Path, rows: Sequence[dict[str, Any]], design: DesignDefinition,
                        *, params: VehicleParameters, figures: Sequence[Path], table: Path,
                        command: str, elapsed_s: float) -> Path:
    """The report: what ran, then per excitation, track support and speed the Ks3 that
    minimise each metric (at the reference Cs3), whether that is distinguishable from the seed
    scatter, and the best (Ks3, Cs3) of the hub RMS."""
    cs3 = _reference_cs3(design)
    percent = f'{100 * design.confidence:.0f} %'
    equal = f'{100 * design.equal_within_fraction:g} %'
    feasible = feasible_ks3(params, design)
    softest = design.ks3_n_per_m[int(np.argmax(feasible))] if feasible.any() else None
    lines = [
        '# Elastic-layer design study', '',
        f'Generated by `{command}` (railvib_ros.analysis.design); do not edit by hand. Every '
        f'run is a row of [{table.name}]({os.path.relpath(table, path.parent)}).', '',
        '## Recommendations', '']
    if softest is None:
        lines += ['No Ks3 of the grid compresses less than '
                  f'{1e3 * design.max_layer_compression_m:g} mm under the static load: none can '
                  'be built.', '']
    else:
        lines += [
            f'The Ks3 a resilient wheel can have: its rubber compresses at most '
            f'{1e3 * design.max_layer_compression_m:g} mm under the static load, so Ks3 ≥ '
            f'{softest:.3g} N/m on this grid. Per excitation and speed, at Cs3 = {cs3:g} N·s/m: '
            f'the range of those Ks3 whose hub-acceleration RMS is not worse than the lowest '
            f'of them by more than {equal} (paired seeds, {percent}, Holm-corrected), the Cs3 '
            f'of the lowest RMS there, and at the best Ks3 the change against the rigid wheel '
            f'(Ks3 {design.ks3_n_per_m[-1]:.3g} N/m) of the hub RMS and the dynamic load factor '
            '(what it buys) and of the car floor a_wk (what it costs; + is worse):', '',
            '| excitation on track | ' + ' | '.join(f'{v * 3.6:.0f} km/h'
                                                    for v in design.speeds_m_per_s) + ' |',
            '|---|' + '---|' * len(design.speeds_m_per_s)]
        for excitation, support in ((e, t) for e in design.excitations
                                    for t in design.track_supports):
            cells = []
            for speed in design.speeds_m_per_s:
                advice = recommendation(rows, design, feasible, excitation=excitation,
                                        track_support=support, speed_m_per_s=speed)
                cells.append(_advice_text(advice, rigid_ks3_n_per_m=design.ks3_n_per_m[-1],
                                          equal=equal))
            lines.append(f'| {excitation} on {support} | ' + ' | '.join(cells) + ' |')
        lines += ['', 'The trade-off over Ks3: [pareto](pareto_hub_rms_vs_floor_awk.png).', '']
    lines += [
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
        f'- "Worse": a Ks3 whose paired seed differences to the best Ks3 (seed s is the same '
        f'track under every Ks3) exceed {equal} of the best mean (a smaller effect is called '
        f'equal) in a one-sided t-test at {100 - 100 * design.confidence:.0f} %, '
        'Holm-corrected over the grid\'s other Ks3 (the best is picked from them). The '
        'minimum is *distinguishable* when some Ks3 of the grid is worse, *interior* when '
        'the best Ks3 is not at an end of the grid.',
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
                found = minimising_interval(summary, design.confidence,
                                            equal_within=design.equal_within_fraction)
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
