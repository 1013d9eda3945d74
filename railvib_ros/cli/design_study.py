"""``railvib design-study``: which elastic-layer Ks3 and Cs3 minimise vibration and wheel
load, and how sure that is — a Ks3 × Cs3 × speed × excitation × track-support grid with N seeds
per point.

Example (the committed report)::

    design_study --output-dir docs/design_study

Runs on Dask (``dask.distributed``): a local cluster of ``--jobs`` workers (its dashboard link
is printed), or an existing cluster given by ``--scheduler tcp://host:8786``; ``--engine
processes`` uses a local process pool instead. Every engine gives the same table.
Defaults come from ``config/design_study.yaml``; the study is
:mod:`railvib_ros.analysis.design`, its report :mod:`railvib_ros.analysis.design_report`;
this command parses the options. Writes ``<output-dir>/design_table.csv`` (the tidy table:
one row per run, its inputs, seed and metrics; ``pandas.read_csv`` reads it), a figure of the
metrics against Ks3 per excitation and track support, the Ks3 × Cs3 maps and ``report.md``.
Bad options or config: one line ``design_study: error: ...``, exit 2, nothing written.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Sequence

from railvib_ros.analysis.design import (
    load_design, run_design, run_design_on_dask, tasks_of, write_design_table)
from railvib_ros.analysis.grid import timed
from railvib_ros.cli.common import command_parser, fill_defaults, name_list, run_cli
from railvib_ros.config import Field, positive
from railvib_ros.errors import ConfigError
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.track.presets import load_track_config

__all__ = ['COMMAND', 'main', 'PROG']

COMMAND = 'design-study'
PROG = f'railvib {COMMAND}'


def _run(arguments: argparse.Namespace) -> int:
    fill_defaults(arguments, COMMAND, {'scheduler_connect_timeout_s': Field(float, positive)})
    if arguments.jobs < 1:
        raise ConfigError(f'--jobs must be >= 1, got {arguments.jobs}')
    if arguments.scheduler and arguments.engine != 'dask':
        raise ConfigError('--scheduler needs --engine dask')
    design = load_design(arguments.config, seed_count=arguments.seeds,
                         excitations=arguments.excitations,
                         track_supports=arguments.track_supports,
                         duration_s=arguments.duration_s)
    vehicle = load_vehicle_config(arguments.vehicle_config)
    tasks = tasks_of(design, vehicle, load_track_config(arguments.track_config))
    from tqdm import tqdm

    with tqdm(total=len(tasks) * len(design.ks3_n_per_m), unit='run', file=sys.stderr,
              disable=arguments.no_progress, desc=PROG) as bar:
        if arguments.engine == 'dask':
            rows, elapsed_s = timed(lambda: run_design_on_dask(
                tasks, scheduler_address=arguments.scheduler, workers=arguments.jobs,
                connect_timeout_s=arguments.scheduler_connect_timeout_s,
                on_runs_done=bar.update,
                on_dashboard=lambda link: print(f'Dask dashboard: {link}', file=sys.stderr)))
        else:
            rows, elapsed_s = timed(lambda: run_design(tasks, jobs=arguments.jobs,
                                                       on_runs_done=bar.update))
    out = arguments.output_dir
    table = write_design_table(out / 'design_table.csv', rows)
    from railvib_ros.analysis.design_report import (
        band_figure, feasible_ks3, map_figure, pareto_figure, write_design_report)

    figures = [band_figure(rows, design, excitation, support,
                           out / f'{excitation}_on_{support}_vs_ks3.png')
               for excitation in design.excitations for support in design.track_supports]
    figures += [map_figure(rows, design, metric, out / f'map_{metric}.png')
                for metric in ('hub_accel_rms_m_per_s2', 'dynamic_load_factor')]
    params = vehicle.preset(design.vehicle_preset)
    figures.append(pareto_figure(rows, design, feasible_ks3(params, design),
                                 out / 'pareto_hub_rms_vs_floor_awk.png'))
    report = write_design_report(out / 'report.md', rows, design, params=params,
                                 figures=figures, table=table,
                                 command=' '.join([PROG] + list(arguments.argv)),
                                 elapsed_s=elapsed_s)
    kind = 'local Dask worker(s)' if arguments.engine == 'dask' else 'local process(es)'
    where = (f'the Dask cluster at {arguments.scheduler}' if arguments.scheduler
             else f'{arguments.jobs} {kind}')
    print(f'{len(rows)} runs ({len(tasks)} tasks) in {elapsed_s:.1f} s on {where}; wrote '
          f'{table}, {report} and {len(figures)} figures')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``design_study``."""
    parser = command_parser(PROG, __doc__)
    parser.add_argument('--config', help='design YAML (default: the package\'s '
                                         'design_study.yaml)')
    parser.add_argument('--vehicle-config', help='vehicle YAML (default: the package\'s)')
    parser.add_argument('--track-config', help='track YAML (default: the package\'s)')
    parser.add_argument('--seeds', type=int, help='seeds per grid point')
    parser.add_argument('--excitations', type=name_list, help='track presets, comma-separated')
    parser.add_argument('--track-supports', type=name_list,
                        help='track supports of vehicle.yaml, comma-separated')
    parser.add_argument('--duration-s', type=float, help='model time per run (s)')
    parser.add_argument('--engine', choices=('dask', 'processes'), default='dask',
                        help='dask (default): a local Dask cluster, or the one at --scheduler; '
                             'processes: a local process pool')
    parser.add_argument('--scheduler', metavar='ADDRESS',
                        help='an existing Dask scheduler (tcp://host:8786) instead of a local '
                             'cluster')
    parser.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                        help='local workers or processes (default: the CPU count)')
    parser.add_argument('--output-dir', type=Path, default=Path('design_out'),
                        help='directory of the table, the figures and report.md')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    arguments_list = list(sys.argv[1:] if argv is None else argv)
    parser.set_defaults(argv=arguments_list)
    return run_cli(PROG, _run, parser, arguments_list)


if __name__ == '__main__':
    raise SystemExit(main())
