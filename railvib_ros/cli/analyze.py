"""``railvib analyze``: the paper's metrics from a recorded bag, per wheel and per Ks3 segment.

Example::

    analyze run_bag --output-dir run_analysis

Reads the step records (std_msgs/Float64MultiArray, layout railvib_ros.protocol.step_record) of
``--topic`` (default /railvib/vehicle/step) from a rosbag2 bag directory or file (sqlite3 or
MCAP), splits the run where Ks3 changed (or the simulator restarted), and writes
``<output-dir>/analysis_metrics.csv`` — one row per segment per wheel: ``segment, start_s,
end_s, steps, ks3_n_per_m, cs3_n_s_per_m, wheel``, the wheel metrics of
railvib_ros.analysis.metrics and the segment's ride comfort per car floor point — and
``analysis_time_history.png`` (Ks3 changes marked). P0 for the force metrics comes from the
vehicle preset (``--preset``). A segment shorter than two fluctuation windows gets an empty
fluctuation coefficient; one shorter than 2 steps is skipped. ``--repair`` first makes a bag
whose recorder was killed readable (as ``bag_repair``). Errors print one line
``analyze: error: ...`` and return 2.
"""
from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from railvib_ros.analysis.bag import (
    output_step_s, read_step_records, Segment, segments, STEP_TOPIC)
from railvib_ros.analysis.comfort import COMFORT_COLUMNS, comfort_row
from railvib_ros.analysis.metrics import (
    acceleration_metrics, DEFAULT_WINDOW_S, force_metrics, WHEEL_METRICS)
from railvib_ros.cli.bag_repair import describe
from railvib_ros.cli.common import run_cli
from railvib_ros.analysis.study import load_study
from railvib_ros.errors import ParameterRangeError
from railvib_ros.model.assembly import assemble, WHEEL_NAMES
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.recording import repair_bag
from railvib_ros.protocol.step_record import StepRecords

__all__ = ['build_parser', 'CSV_COLUMNS', 'main', 'PROG', 'SEGMENT_KEYS', 'segment_rows']

PROG = 'railvib analyze'
SEGMENT_KEYS = ('segment', 'start_s', 'end_s', 'steps', 'ks3_n_per_m', 'cs3_n_s_per_m', 'wheel')
CSV_COLUMNS = SEGMENT_KEYS + WHEEL_METRICS + COMFORT_COLUMNS


def segment_rows(records: StepRecords, found: list[Segment], *, static_load_n: float,
                 window_s: float = DEFAULT_WINDOW_S) -> list[dict[str, Any]]:
    """Metrics rows (CSV_COLUMNS) of every segment in ``found``
    (:func:`railvib_ros.analysis.bag.segments`) but its transitions."""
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
        comfort = comfort_row(records.floor_acceleration_m_per_s2[part], step_s=step_s)
        for index, wheel in enumerate(WHEEL_NAMES):
            rows.append({'segment': number, 'start_s': float(records.time_s[segment.start]),
                         'end_s': float(records.time_s[segment.stop - 1]),
                         'steps': segment.stop - segment.start,
                         'ks3_n_per_m': segment.stiffness_n_per_m,
                         'cs3_n_s_per_m': segment.damping_n_s_per_m, 'wheel': wheel,
                         **{name: float(values[name][index]) for name in WHEEL_METRICS},
                         **comfort})
    return rows


def _format(value: Any) -> Any:
    if isinstance(value, float):
        return '' if math.isnan(value) else f'{value:.10g}'
    return value


def _analyze(arguments: argparse.Namespace) -> int:
    if arguments.repair:
        print(describe(repair_bag(Path(arguments.bag))))
    records = read_step_records(arguments.bag, topic=arguments.topic)
    params = load_vehicle_config(arguments.config).preset(arguments.preset)
    static_load = assemble(params).contact.static_load_n
    study = load_study()
    window_s = arguments.window_s or study.fluctuation_window_s
    step_s = output_step_s(records)
    # a ramped live change goes in stages of elastic_layer_ramp_stage_s, and every stream
    # segment starts at rest with its rear axle analysis_start_s behind: transitions
    stage_s = load_vehicle_config(arguments.config).simulation.elastic_layer_ramp_stage_s
    found = segments(records, transition_steps=int(round(2 * stage_s / step_s)),
                     settle_steps=int(round(study.analysis_start_s / step_s)))
    rows = segment_rows(records, found, static_load_n=static_load, window_s=window_s)
    out = Path(arguments.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / 'analysis_metrics.csv'
    with csv_path.open('w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=CSV_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({key: _format(value) for key, value in row.items()})
    written = [csv_path]
    if not arguments.no_figures:
        from railvib_ros.analysis.figures import bag_time_history_figure

        changes = [float(records.time_s[s.start]) for s in found[1:]]
        written.append(bag_time_history_figure(
            records.time_s, records.hub_acceleration_m_per_s2, records.contact_force_n,
            changes, records.stiffness_n_per_m, out / 'analysis_time_history.png',
            wheel_names=WHEEL_NAMES, title=f'{arguments.bag}: {arguments.topic}'))
    skipped = '; '.join(f'{records.time_s[s.start]:.3f}-{records.time_s[s.stop - 1]:.3f} s'
                        for s in found if s.transition)
    print(f'{records.time_s.size} step records, {len(found)} segment(s), '
          f'{int(records.starved.sum())} starved step(s), '
          f'{int(records.segment.max()) + 1} stream segment(s), '
          f'{int(records.bridged.sum())} bridged step(s)'
          + (f'; not analysed (settling, ramps): {skipped}' if skipped else ''))
    print(f'{"seg":>3s} {"Ks3 N/m":>10s} {"from s":>8s} {"to s":>8s}  {"wheel":14s} '
          f'{"range":>9s} {"rms":>9s} {"fluct":>7s} {"dP/P0":>7s}')
    for row in rows:
        print(f'{row["segment"]:3d} {row["ks3_n_per_m"]:10.4g} {row["start_s"]:8.3f} '
              f'{row["end_s"]:8.3f}  {row["wheel"]:14s} {row["accel_range_m_per_s2"]:9.4g} '
              f'{row["accel_rms_m_per_s2"]:9.4g} {row["fluctuation_coefficient"]:7.4f} '
              f'{row["unloading_ratio"]:7.4f}')
    for path in written:
        print(f'wrote {path}')
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', help='rosbag2 bag directory (or .mcap / .db3 file)')
    parser.add_argument('--topic', default=STEP_TOPIC, help=f'step topic (default {STEP_TOPIC})')
    parser.add_argument('--output-dir', default='analysis_out', help='where to write CSV + PNG')
    parser.add_argument('--config', help='vehicle YAML for P0 (default: the package\'s)')
    parser.add_argument('--preset', help='vehicle preset for P0 (default: default_preset)')
    parser.add_argument('--window-s', type=float,
                        help='fluctuation-coefficient window (s; default: study.yaml\'s '
                        'fluctuation_window_s, as the sweep)')
    parser.add_argument('--no-figures', action='store_true', help='write the CSV only')
    parser.add_argument('--repair', action='store_true',
                        help='first repair a bag whose recorder was killed (as bag_repair)')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``analyze``."""
    return run_cli(PROG, _analyze, build_parser(), argv)


if __name__ == '__main__':
    raise SystemExit(main())
