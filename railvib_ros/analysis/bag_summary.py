"""The paper's metrics of a recorded bag, per wheel and per Ks3 segment (no ROS).

:func:`write_bag_analysis` reads the step records of a topic of a rosbag2 bag
(:mod:`railvib_ros.analysis.bag`), splits the run where Ks3 changed (or the simulator
restarted), leaves out the settling and ramp transitions, and writes
``analysis_metrics.csv`` — one row per segment per wheel (:data:`CSV_COLUMNS`, see
:func:`segment_rows`) — and ``analysis_time_history.png`` (Ks3 changes marked). P0 for the
force metrics comes from the vehicle preset; the fluctuation window, the settling time and the
ramp stages from ``config/study.yaml`` and ``config/vehicle.yaml``, as the sweep's.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from railvib_ros.analysis.bag import (
    output_step_s, read_step_records, Segment, segments, STEP_TOPIC, streamed_track_s)
from railvib_ros.analysis.comfort import COMFORT_COLUMNS, comfort_columns, comfort_metrics
from railvib_ros.analysis.metrics import (
    acceleration_metrics, DEFAULT_WINDOW_S, force_metrics, WHEEL_METRICS)
from railvib_ros.analysis.study import load_study
from railvib_ros.analysis.table import write_table
from railvib_ros.config import load_yaml
from railvib_ros.errors import ParameterRangeError
from railvib_ros.model.assembly import assemble, WHEEL_NAMES
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.protocol.graph import parameters_file, TRACK_NODE
from railvib_ros.protocol.step_record import StepRecords

__all__ = ['coverage_lines', 'CSV_COLUMNS', 'SEGMENT_KEYS', 'segment_rows', 'write_bag_analysis']

# a stream stopped while running ends up to its lead ahead of the last step (the generator's
# lead_s, config/nodes.yaml): that tail is not a gap; what is missing beyond it is
_TAIL_MARGIN_S = 0.05

SEGMENT_KEYS = ('segment', 'start_s', 'end_s', 'steps', 'under_sampled_steps', 'ks3_n_per_m',
                'cs3_n_s_per_m', 'wheel')
CSV_COLUMNS = SEGMENT_KEYS + WHEEL_METRICS + COMFORT_COLUMNS


def segment_rows(records: StepRecords, found: list[Segment], *, static_load_n: float,
                 window_s: float = DEFAULT_WINDOW_S) -> list[dict[str, Any]]:
    """Metrics rows (CSV_COLUMNS) of every segment in ``found``
    (:func:`railvib_ros.analysis.bag.segments`) but its transitions. A segment shorter than
    two fluctuation windows gets a NaN fluctuation coefficient; one shorter than 2 steps is
    left out."""
    step_s = output_step_s(records)
    rows: list[dict[str, Any]] = []
    for number, segment in enumerate(found):
        part = slice(segment.start, segment.stop)
        if segment.stop - segment.start < 2 or segment.transition:
            continue
        accel = records.hub_acceleration_m_per_s2[part]
        try:
            values = acceleration_metrics(accel, step_s=step_s, window_s=window_s)
        except ParameterRangeError:  # shorter than two windows: no fluctuation coefficient
            # two windows of whole steps (a half-step window rounds to too few of them)
            values = acceleration_metrics(accel, step_s=step_s,
                                          window_s=(accel.shape[0] // 2) * step_s)
            values['fluctuation_coefficient'] = np.full(accel.shape[1], np.nan)
        values.update(force_metrics(records.contact_force_n[part], static_load_n=static_load_n,
                                    step_s=step_s, contact_lost=records.contact_lost[part]))
        comfort = comfort_columns(comfort_metrics(records.floor_acceleration_m_per_s2[part],
                                                  step_s=step_s))
        for index, wheel in enumerate(WHEEL_NAMES):
            rows.append({'segment': number, 'start_s': float(records.time_s[segment.start]),
                         'end_s': float(records.time_s[segment.stop - 1]),
                         'steps': segment.stop - segment.start,
                         'under_sampled_steps': int(records.under_sampled[part].sum()),
                         'ks3_n_per_m': segment.stiffness_n_per_m,
                         'cs3_n_s_per_m': segment.damping_n_s_per_m, 'wheel': wheel,
                         **{name: float(values[name][index]) for name in WHEEL_METRICS},
                         **comfort})
    return rows


def _summary_lines(records: StepRecords, found: list[Segment],
                   rows: list[dict[str, Any]]) -> list[str]:
    """What the bag holds and the main metrics per segment and wheel, as text lines."""
    skipped = '; '.join(f'{records.time_s[s.start]:.3f}-{records.time_s[s.stop - 1]:.3f} s'
                        for s in found if s.transition)
    lines = [f'{records.time_s.size} step records, {len(found)} segment(s), '
             f'{int(records.starved.sum())} starved step(s), '
             f'{int(records.segment.max()) + 1} stream segment(s), '
             f'{int(records.bridged.sum())} bridged step(s), '
             f'{int(records.under_sampled.sum())} under-sampled step(s)'
             + (f'; not analysed (settling, ramps): {skipped}' if skipped else ''),
             f'{"seg":>4s} {"Ks3 N/m":>10s} {"from s":>8s} {"to s":>8s}  {"wheel":14s} '
             f'{"range":>9s} {"rms":>9s} {"fluct":>7s} {"dP/P0":>7s}']
    lines += [f'{row["segment"]:3d}{"*" if row["under_sampled_steps"] else " "} '
              f'{row["ks3_n_per_m"]:10.4g} {row["start_s"]:8.3f} '
              f'{row["end_s"]:8.3f}  {row["wheel"]:14s} {row["accel_range_m_per_s2"]:9.4g} '
              f'{row["accel_rms_m_per_s2"]:9.4g} {row["fluctuation_coefficient"]:7.4f} '
              f'{row["unloading_ratio"]:7.4f}' for row in rows]
    if any(row['under_sampled_steps'] for row in rows):
        lines.append('* under-sampled steps in the segment: an impact its input rate could '
                     'not carry, forces may be off by more than 2 % of P0 (under_sampled_steps '
                     'in the CSV; run it with the stream at the sub-step rate: '
                     'docs/defects.md)')
    return lines


def write_bag_analysis(bag: Path | str, output_dir: Path, *, topic: str = STEP_TOPIC,
                       vehicle_config: Path | str | None = None, preset: str | None = None,
                       window_s: float | None = None, figures: bool = True) -> list[str]:
    """Analyse the step records of ``topic`` in ``bag`` and write the CSV (and the figure)
    into ``output_dir`` (module docstring).

    Args:
        vehicle_config, preset: the vehicle YAML and preset of P0 (default: the package's
            file and its default preset).
        window_s: the fluctuation-coefficient window (s; default: study.yaml's).

    Returns:
        The summary as text lines: the bag, the metrics per segment and wheel, the files
        written.

    Raises:
        RailvibError: an unreadable bag, a missing topic, a bad config.
    """
    records = read_step_records(bag, topic=topic)
    vehicle = load_vehicle_config(vehicle_config)
    static_load_n = assemble(vehicle.preset(preset)).contact.static_load_n
    study = load_study()
    step_s = output_step_s(records)
    # a ramped live change goes in stages of elastic_layer_ramp_stage_s, and every stream
    # segment starts at rest with its rear axle analysis_start_s behind: transitions
    stage_s = vehicle.simulation.elastic_layer_ramp_stage_s
    found = segments(records, transition_steps=int(round(2 * stage_s / step_s)),
                     settle_steps=int(round(study.analysis_start_s / step_s)))
    rows = segment_rows(records, found, static_load_n=static_load_n,
                        window_s=window_s or study.fluctuation_window_s)
    written = [write_table(output_dir / 'analysis_metrics.csv', CSV_COLUMNS, rows,
                           significant_digits=10)]
    if figures:
        from railvib_ros.analysis.figures import bag_time_history_figure

        changes = [float(records.time_s[s.start]) for s in found[1:]]
        written.append(bag_time_history_figure(
            records.time_s, records.hub_acceleration_m_per_s2, records.contact_force_n,
            changes, records.stiffness_n_per_m, output_dir / 'analysis_time_history.png',
            wheel_names=WHEEL_NAMES, title=f'{bag}: {topic}',
            under_sampled=records.under_sampled))
    return (_summary_lines(records, found, rows)
            + coverage_lines(records, streamed_track_s(bag, step_topic=topic), step_s)
            + [f'wrote {path}' for path in written])


def coverage_lines(records: StepRecords, streamed_s: float | None, step_s: float) -> list[str]:
    """What the bag's steps leave out: steps missing inside a simulator run (the recording's
    gaps), and track streamed but never simulated (a simulator that ended or restarted, or a
    wait for input), as text lines; none when everything is covered."""
    lines = []
    runs = list(dict.fromkeys(records.run_id.tolist()))
    for number, run in enumerate(runs, start=1):
        steps = records.step_index[records.run_id == run]
        missing = int(steps.max() - steps.min() + 1 - np.unique(steps).size)
        if missing:
            lines.append(f'coverage: {missing} step(s) of simulator run {number} are not in the '
                         'bag (the recording has gaps)')
    simulated_s = records.step_index.size * step_s
    lead_s = load_yaml(parameters_file())[TRACK_NODE]['ros__parameters']['lead_s']
    if streamed_s is not None and streamed_s - simulated_s > lead_s + _TAIL_MARGIN_S:
        lines.append(f'coverage: {streamed_s - simulated_s:.3f} s of the {streamed_s:.3f} s of '
                     f'track streamed were never simulated ({len(runs)} simulator run(s), '
                     f'{int(records.starved.sum())} wait(s) for input)')
    return lines
