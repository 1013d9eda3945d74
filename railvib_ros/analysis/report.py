"""The study report: our sweep results beside the paper's stated findings (markdown).

The paper's findings (section 4 of the paper): the range of the wheel vertical acceleration
is V-shaped in Ks3 with its minimum near 2.4e3 N/m; the fluctuation coefficient has minima
near 2.1e3 / 3.0e3 / 3.3e3 N/m for conditions 1 / 2 / 3; the acceleration spans about
±15 / ±8 / ±4 m/s². For a preset with ``sweep_ks3_scale`` s the paper's stiffnesses are
compared as value × s.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from railvib_ros.analysis.statistics import minimising_interval, paired_summary
from railvib_ros.analysis.study import SweepResult
from railvib_ros.model.assembly import assemble, modal_frequencies_hz, dominant_dof
from railvib_ros.model.integrator import newmark_frequency_ratio
from railvib_ros.model.parameters import Integrator, VehicleParameters
from railvib_ros.model.presets import VehicleConfig

__all__ = ['metric_curve', 'PAPER_FLUCTUATION_MIN_KS3_N_PER_M', 'PAPER_KS3_STEP_N_PER_M',
           'PAPER_RANGE_MIN_KS3_N_PER_M', 'PAPER_SPAN_M_PER_S2', 'REASONS', 'scatter_verdict',
           'seed_values', 'v_shape', 'V_SHAPE_DEPTH', 'write_markdown', 'write_report']

PAPER_RANGE_MIN_KS3_N_PER_M = 2.4e3
PAPER_FLUCTUATION_MIN_KS3_N_PER_M = (2.1e3, 3.0e3, 3.3e3)
PAPER_SPAN_M_PER_S2 = (15.0, 8.0, 4.0)
PAPER_KS3_STEP_N_PER_M = 0.2e3
V_SHAPE_DEPTH = 0.01  # both ends at least 1 % above the interior minimum


def metric_curve(rows: Sequence[dict[str, Any]], *, preset: str, condition: str, metric: str,
                 wheel: str) -> tuple[np.ndarray, np.ndarray]:
    """Ks3 values (ascending, N/m) and the seed mean of ``metric`` at each, for one wheel."""
    values: dict[float, list[float]] = {}
    for row in rows:
        if row['preset'] == preset and row['condition'] == condition and row['wheel'] == wheel:
            values.setdefault(float(row['ks3_n_per_m']), []).append(float(row[metric]))
    ks3 = np.array(sorted(values))
    return ks3, np.array([np.mean(values[k]) for k in ks3])


def seed_values(rows: Sequence[dict[str, Any]], *, preset: str, condition: str, metric: str,
                wheel: str) -> tuple[np.ndarray, np.ndarray]:
    """Ks3 values (ascending, N/m) and ``metric`` per Ks3 and seed (k, seeds), one wheel."""
    table = {(float(r['ks3_n_per_m']), int(r['seed'])): float(r[metric]) for r in rows
             if r['preset'] == preset and r['condition'] == condition and r['wheel'] == wheel}
    ks3 = sorted({k for k, _ in table})
    seeds = sorted({s for _, s in table})
    return np.array(ks3), np.array([[table[k, s] for s in seeds] for k in ks3])


def scatter_verdict(ks3: np.ndarray, values: np.ndarray, confidence: float = 0.9) -> str:
    """Whether the minimum over Ks3 of ``values`` (k, seeds) stands out from the seed scatter
    (paired test of :func:`railvib_ros.analysis.statistics.minimising_interval`)."""
    if values.shape[1] < 2:
        return 'one seed: no scatter known'
    found = minimising_interval(paired_summary(ks3, values, confidence), confidence)
    kept = ks3[~found.worse]
    return (f'min at {found.best_ks3_n_per_m:.4g} N/m; '
            + (f'{kept.size} of {ks3.size} Ks3 not worse ({100 * confidence:.0f} %, paired '
               f'over {values.shape[1]} seeds)'
               if found.distinguishable else
               f'no Ks3 worse beyond the scatter of {values.shape[1]} seeds'))


def v_shape(ks3: np.ndarray, values: np.ndarray) -> tuple[float, bool]:
    """Ks3 at the minimum and whether the curve is V-shaped (interior minimum, both ends
    at least :data:`V_SHAPE_DEPTH` above it)."""
    index = int(np.argmin(values))
    low = values[index]
    interior = 0 < index < len(values) - 1
    deep = bool(low > 0 and values[0] >= low * (1 + V_SHAPE_DEPTH)
                and values[-1] >= low * (1 + V_SHAPE_DEPTH))
    return float(ks3[index]), bool(interior and deep)


def _spread(values: np.ndarray) -> float:
    """(max − min)/min of a curve (relative variation over Ks3)."""
    return float((values.max() - values.min()) / values.min()) if values.min() > 0 else np.inf


def _model_facts(params: VehicleParameters, ks3: np.ndarray, model_step_s: float,
                 integrator: Integrator) -> list[str]:
    lines = []
    low = assemble(params.with_elastic_layer(stiffness_n_per_m=float(ks3.min())))
    high = assemble(params.with_elastic_layer(stiffness_n_per_m=float(ks3.max())))
    k_h = low.contact.tangent_stiffness_n_per_m
    lines.append(f'- static wheel load P0 = {low.contact.static_load_n:.4g} N, linearised '
                 f'Hertz stiffness k_H = {k_h:.4g} N/m; Ks3/k_H = {ks3.min() / k_h:.3g} to '
                 f'{ks3.max() / k_h:.3g}.')
    hub_modes_hz = []
    for label, matrices in (('lowest', low), ('highest', high)):
        freqs, shapes = modal_frequencies_hz(matrices)
        hub = [f for f, s in zip(freqs, shapes.T)
               if dominant_dof(s, matrices.mass).startswith('hub_')]
        wheelset = [f for f, s in zip(freqs, shapes.T)
                    if dominant_dof(s, matrices.mass).startswith('wheelset')]
        lines.append(f'- {label} Ks3: hub-on-contact modes {min(hub):.1f}-{max(hub):.1f} Hz, '
                     f'wheelset modes {min(wheelset):.3g}-{max(wheelset):.3g} Hz.')
        hub_modes_hz += hub
    hub_hz = round(min(hub_modes_hz), 1)  # the lowest hub mode: the one Newmark shifts least
    if integrator is Integrator.EXACT:
        used = 'none with the exact propagator used'
    else:
        used = (f'{newmark_frequency_ratio(hub_hz, model_step_s):.4f} at the {model_step_s:g} s '
                'model step used')
    lines.append(f'- Newmark (α = 0.25, δ = 0.5) frequency ratio of a {hub_hz:g} Hz mode: {used}, '
                 f'{newmark_frequency_ratio(hub_hz, 1e-3):.3f} at the paper\'s 1 ms; 1000 Hz '
                 'excitation at 1 ms would alias (Nyquist 500 Hz).')
    return lines


def _verdict(flag: bool) -> str:
    return 'agrees' if flag else 'does not agree'


def write_report(path: Path, result: SweepResult, *, vehicle: VehicleConfig,
                 figures: dict[str, list[Path]] | None = None) -> Path:
    """Write the markdown report of a sweep to ``path`` (figures linked relative to it)."""
    study = result.study
    wheel = study.report_wheel
    rows = result.rows
    presets = list(dict.fromkeys(t.preset for t in result.tasks))
    lines = ['# The paper\'s elastic-wheel stiffness study, re-run', '',
             'Generated by `sweep --report` (railvib_ros.analysis.report); do not edit by hand.',
             '']
    runs = sum(len(t.ks3_n_per_m) for t in result.tasks)
    ks3_text = ('Table 2 × sweep_ks3_scale of each preset' if study.ks3_n_per_m is None
                else 'as listed')
    seeds = 'each condition\'s own seed' if study.seeds is None else ', '.join(
        map(str, study.seeds))
    lines += [
        '## What was run', '',
        f'- {runs} runs: presets {", ".join(presets)}; conditions '
        f'{", ".join(study.track_conditions)}; seeds: {seeds}.',
        f'- Ks3: {ks3_text}; '
        f'{study.duration_s:g} s per run at a {study.output_step_s:g} s output step, '
        f'{study.integrator.value} integration, linear contact, '
        f'{vehicle.simulation.rail_reconstruction.value} rail between its '
        f'{", ".join(sorted({str(t.substeps) for t in result.tasks}))} samples per output '
        'step.',
        f'- Metrics of the `{wheel}` hub over {study.analysis_start_s:g}-{study.duration_s:g} s '
        '(fluctuation coefficient: coefficient of variation of the '
        f'{study.fluctuation_window_s:g} s peak envelope, our definition — the paper gives '
        'none; see docs/study.md, "Metric definitions").',
        f'- Wall time {result.elapsed_s:.2f} s.', '']
    condition_index = {name: i for i, name in enumerate(study.track_conditions)}
    for preset in presets:
        params = vehicle.presets[preset]
        scale = params.sweep_ks3_scale
        task = next(t for t in result.tasks if t.preset == preset)
        lines += [f'## Preset `{preset}`', '']
        model_step = study.output_step_s / max(t.substeps for t in result.tasks
                                               if t.preset == preset)
        lines += _model_facts(params, task.ks3_n_per_m, model_step, study.integrator) + ['']
        if figures and preset in figures:
            for figure in figures[preset]:
                relative = os.path.relpath(figure, path.parent)
                lines.append(f'![{figure.stem}]({relative})')
            lines.append('')
        summary = ['| finding | paper | ours | verdict |', '|---|---|---|---|']
        ranges_at_mid = []
        for condition in dict.fromkeys(t.condition for t in result.tasks if t.preset == preset):
            number = condition_index.get(condition, 0)
            curves = [metric_curve(rows, preset=preset, condition=condition, metric=metric,
                                   wheel=wheel)
                      for metric in ('accel_range_m_per_s2', 'fluctuation_coefficient',
                                     'accel_max_m_per_s2', 'accel_min_m_per_s2',
                                     'accel_mean_m_per_s2', 'unloading_ratio',
                                     'sperling_wz_car_floor_centre',
                                     'iso2631_awk_m_per_s2_car_floor_centre')]
            ks3 = curves[0][0]
            rng, fluct, high, low, mean, unload, wz, awk = (curve for _, curve in curves)
            ranges_at_mid.append(float(np.median(rng)))
            lines += [f'### {condition}', '',
                      '| Ks3 (N/m) | range (m/s²) | fluct. coeff. | max | min | mean (m/s²) '
                      '| ΔP/P0 | Wz (centre) | a_wk (m/s²) |',
                      '|---|---|---|---|---|---|---|---|---|']
            for i, k in enumerate(ks3):
                lines.append(f'| {k:.4g} | {rng[i]:.6g} | {fluct[i]:.5f} | {high[i]:.5g} | '
                             f'{low[i]:.5g} | {mean[i]:.3g} | {unload[i]:.4g} | {wz[i]:.4f} | '
                             f'{awk[i]:.4g} |')
            lines.append('')
            range_min, range_v = v_shape(ks3, rng)
            fluct_min, fluct_v = v_shape(ks3, fluct)
            scatter = {metric: scatter_verdict(*seed_values(
                rows, preset=preset, condition=condition, metric=metric, wheel=wheel))
                for metric in ('accel_range_m_per_s2', 'fluctuation_coefficient')}
            paper_range = PAPER_RANGE_MIN_KS3_N_PER_M * scale
            tolerance = PAPER_KS3_STEP_N_PER_M * scale * 1.01
            if number < len(PAPER_FLUCTUATION_MIN_KS3_N_PER_M):
                paper_fluct = PAPER_FLUCTUATION_MIN_KS3_N_PER_M[number] * scale
                paper_span = PAPER_SPAN_M_PER_S2[number]
            else:
                paper_fluct, paper_span = np.nan, np.nan
            span = max(abs(high.max()), abs(low.min()))
            summary.append(
                f'| {condition}: range V-shaped, min near {paper_range:.3g} N/m | '
                f'V, min {paper_range:.3g} | {"V" if range_v else "not V"}, min at '
                f'{range_min:.4g} N/m, variation over Ks3 {100 * _spread(rng):.3g} %; seeds: '
                f'{scatter["accel_range_m_per_s2"]} | '
                f'{_verdict(range_v and abs(range_min - paper_range) <= tolerance)} |')
            summary.append(
                f'| {condition}: fluctuation minimum near {paper_fluct:.3g} N/m | '
                f'{paper_fluct:.3g} | {"V" if fluct_v else "not V"}, min at {fluct_min:.4g} '
                f'N/m, variation {100 * _spread(fluct):.3g} %; seeds: '
                f'{scatter["fluctuation_coefficient"]} | '
                f'{_verdict(fluct_v and abs(fluct_min - paper_fluct) <= tolerance)} |')
            summary.append(
                f'| {condition}: acceleration span ±{paper_span:g} m/s² | ±{paper_span:g} | '
                f'{low.min():.4g} to {high.max():.4g} m/s² | '
                f'{_verdict(paper_span / 1.5 <= span <= paper_span * 1.5)} |')
        decreasing = all(a > b for a, b in zip(ranges_at_mid, ranges_at_mid[1:]))
        summary.append(f'| range falls from condition 1 to 3 | yes | '
                       f'{"yes" if decreasing else "no"} (median ranges '
                       f'{", ".join(f"{v:.4g}" for v in ranges_at_mid)} m/s²) | '
                       f'{_verdict(decreasing)} |')
        lines += [f'### `{preset}` against the paper', ''] + summary + ['']
    lines += ['## Why we differ', '', *REASONS]
    return write_markdown(path, lines)


def write_markdown(path: Path, lines: Sequence[str]) -> Path:
    """Write ``lines`` as a text file ending in a newline (the directory made if needed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path


REASONS = [
    '- **As printed, Ks3 barely couples the hub.** With Table 1 as printed (N/m) the elastic '
    'layer is ~1e-6 of the ~1.5e9 N/m contact stiffness, so the hub is a 300 kg mass on the '
    'contact spring (~360-370 Hz: model facts above) and practically decoupled from the wheel'
    ' centre: changing Ks3 over 1.42e3-3.62e3 N/m moves the hub response by parts per '
    "million. No V shape can come out of such a model; the paper's curves cannot be "
    'reproduced from its own table.',
    '- **The excitation is corrugation, not track geometry.** 500-1500 Hz at any metro speed '
    'are centimetre wavelengths; a 0.2 mm peak at ~1 kHz means rail accelerations of '
    '(2π·1 kHz)²·0.2 mm ≈ 8e3 m/s², and the hub, riding on the stiff contact spring above its '
    'hub resonance, follows most of it: hub accelerations of thousands of m/s², not '
    '±15 m/s². The paper\'s ±15/±8/±4 m/s² are consistent with excitation far below the hub '
    'mode, or with a rail input in other units — the paper does not say which.',
    '- **The paper\'s sampling cannot carry its bands.** At its 1 ms step the Nyquist limit is '
    '500 Hz: every band it uses aliases. We integrate at the 10 kHz sample rate of the track '
    'presets (10 sub-steps of 0.1 ms) with the rail input per sub-step. Average-acceleration '
    'Newmark at 1 ms also shortens the apparent frequency of the hub mode by ~25 % '
    '(0.4 % at 0.1 ms), which alone would shift any resonance-driven optimum.',
    '- **Linear contact is outside its validity here.** ΔP/P0 > 1 means the linearised force '
    'goes below zero: a real wheel would lose contact (use contact hertz for single runs). '
    'The paper linearises for relative displacements < 0.05 mm, but its own 0.2 mm inputs '
    'exceed that.',
    '- **Physical preset.** With Ks3 = Table 2 read as kN/m (1.4-3.6 MN/m, softer than real '
    'resilient wheels of 50-200 MN/m), the elastic layer does set the wheelset-hub coupling, '
    'but the hub response to kHz corrugation is still governed by the contact spring and '
    'the hub mass; Ks3 changes the range by the percentages listed above, without the '
    'paper\'s V shape at 2.4e6 N/m unless the table says so.',
    '- **Undefined metric.** The paper never defines its fluctuation coefficient; ours (CV of '
    'the peak envelope) may not be the paper\'s, so the fluctuation minima are the least '
    'comparable finding.',
]
