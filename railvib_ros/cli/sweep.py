"""``railvib sweep``: the paper's stiffness study, Ks3 values × track conditions × seeds × presets.

Example::

    sweep --output-dir sweep_out --report docs/study/report.md

Defaults come from ``config/study.yaml`` (Table 2 × paper conditions 1–3 for the as-printed
and the physical preset); the study and its runner are :mod:`railvib_ros.analysis.study`,
this command parses the options into a study. Tasks run in parallel processes (``--jobs``),
each with single-threaded BLAS.

Writes ``<output-dir>/sweep_metrics.csv`` — one row per run per wheel: ``preset, condition,
seed, ks3_n_per_m, wheel``, the wheel metrics of :mod:`railvib_ros.analysis.metrics` and the
run's ride-comfort values per car floor point (the same on the 8 rows of a run) — and the
paper-style PNG figures (:mod:`railvib_ros.analysis.figures`); ``--report`` also writes the
markdown comparison with the paper (:mod:`railvib_ros.analysis.report`). A bad option or
config prints one line ``sweep: error: ...`` and returns 2.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path
from typing import Any, Sequence

from railvib_ros.analysis.study import (
    build_tasks, load_study, run_sweep, StudyDefinition, write_metrics_csv)
from railvib_ros.cli.common import (
    command_parser, integer_list, name_list, positive_float_list, run_cli)
from railvib_ros.config import finite_positive
from railvib_ros.model.parameters import Integrator
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.track.presets import load_track_config

__all__ = ['build_parser', 'main', 'PROG', 'study_from_arguments']

PROG = 'railvib sweep'


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    parser = command_parser(PROG, __doc__)
    parser.add_argument('--study', help='study YAML (default: the package\'s study.yaml)')
    parser.add_argument('--vehicle-config', help='vehicle YAML (default: the package\'s)')
    parser.add_argument('--track-config', help='track YAML (default: the package\'s)')
    parser.add_argument('--presets', type=name_list, help='vehicle presets, comma-separated')
    parser.add_argument('--ks3', type=positive_float_list, metavar='N_PER_M,...',
                        help='Ks3 values (N/m) for every preset, instead of Table 2')
    parser.add_argument('--conditions', type=name_list, help='track presets, comma-separated')
    parser.add_argument('--seeds', type=integer_list, help='synthesis seeds, comma-separated')
    parser.add_argument('--duration-s', type=float, help='model time per run (s)')
    parser.add_argument('--integrator', choices=[i.value for i in Integrator])
    parser.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                        help='worker processes (default: the CPU count)')
    parser.add_argument('--output-dir', type=Path, default=Path('sweep_out'),
                        help='directory for sweep_metrics.csv and the figures')
    parser.add_argument('--no-figures', action='store_true', help='write the CSV only')
    parser.add_argument('--report', type=Path, help='also write the markdown report here '
                                                    '(figures go next to it)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    return parser


def study_from_arguments(arguments: argparse.Namespace) -> StudyDefinition:
    """The study file with the command-line overrides applied.

    Raises:
        ConfigError: bad file or override.
    """
    study = load_study(arguments.study)
    changes: dict[str, Any] = {}
    if arguments.presets:
        changes['vehicle_presets'] = tuple(arguments.presets)
    if arguments.ks3:
        changes['ks3_n_per_m'] = tuple(arguments.ks3)
    if arguments.conditions:
        changes['track_conditions'] = tuple(arguments.conditions)
    if arguments.seeds:
        changes['seeds'] = tuple(arguments.seeds)
    if arguments.duration_s is not None:
        changes['duration_s'] = finite_positive('--duration-s', arguments.duration_s)
    if arguments.integrator:
        changes['integrator'] = Integrator(arguments.integrator)
    return dataclasses.replace(study, **changes)


def _sweep(arguments: argparse.Namespace) -> int:
    study = study_from_arguments(arguments)
    vehicle = load_vehicle_config(arguments.vehicle_config)
    track = load_track_config(arguments.track_config)
    tasks = build_tasks(study, vehicle, track)
    from tqdm import tqdm

    with tqdm(total=sum(len(task.ks3_n_per_m) for task in tasks), unit='run', file=sys.stderr,
              disable=arguments.no_progress, desc=PROG) as bar:
        result = run_sweep(tasks, study, jobs=arguments.jobs, on_runs_done=bar.update)
    csv_path = arguments.output_dir / 'sweep_metrics.csv'
    write_metrics_csv(csv_path, result.rows)
    written = [csv_path]
    figure_dir = arguments.report.parent if arguments.report else arguments.output_dir
    figures: dict[str, list[Path]] = {}
    if not arguments.no_figures or arguments.report:
        from railvib_ros.analysis.figures import sweep_figures

        figures = sweep_figures(result, figure_dir)
        written += [path for paths in figures.values() for path in paths]
    if arguments.report:
        from railvib_ros.analysis.report import write_report

        write_report(arguments.report, result, vehicle=vehicle, figures=figures)
        written.append(arguments.report)
    runs = sum(len(task.ks3_n_per_m) for task in result.tasks)
    print(f'{runs} runs ({len(result.tasks)} tasks, {study.duration_s:g} s each) in '
          f'{result.elapsed_s:.2f} s with {min(arguments.jobs, len(tasks))} process(es)')
    for path in written:
        print(f'wrote {path}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sweep``."""
    return run_cli(PROG, _sweep, build_parser(), argv)


if __name__ == '__main__':
    raise SystemExit(main())
