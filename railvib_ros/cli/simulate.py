"""``railvib simulate``: run the model on a preset and a front-axle irregularity CSV; write
outputs.

The input CSV has a header and the columns ``position_m,left_m,right_m``: one row per 1 ms
output step, the track position of the front axle and the left/right rail heights there (m).
Trailing axles see the same profile at their own positions. The run starts where every axle
is on the given rail: at the first row whose position is the vehicle's axle span (front to rear
axle) beyond the first sample, at rest in static equilibrium on the rail under the 8 wheels
(an axle entering the profile mid-run would kink its input and ring the hubs). Between samples
the rail is continued by the configured reconstruction; it looks a few samples ahead, so for
the last steps the rail is continued smoothly past the last sample. The output CSV has
``time_s`` (from the start), ``position_m`` (the front axle's) and, per wheel,
``hub_accel_<wheel>_m_per_s2``, ``contact_force_<wheel>_n`` and ``contact_lost_<wheel>``
(0/1). The printed statistics leave out the settling from rest, the first
``analysis_start_s`` of ``config/study.yaml``.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from railvib_ros.analysis.grid import analysis_slice
from railvib_ros.analysis.study import load_study
from railvib_ros.cli.common import (
    add_simulation_arguments, add_vehicle_arguments, command_parser, run_cli,
    simulation_from_arguments)
from railvib_ros.errors import ConfigError, InputFileError
from railvib_ros.model.assembly import WHEEL_NAMES
from railvib_ros.model.outputs import RunResult
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.wheel_inputs import trailing_distances_m, wheel_inputs_from_samples
from railvib_ros.track.plausibility import load_rail_bounds

__all__ = ['first_step_on_the_rail', 'INPUT_COLUMNS', 'main', 'read_profile_csv',
           'write_outputs_csv']

INPUT_COLUMNS = ('position_m', 'left_m', 'right_m')

PROG = 'railvib simulate'


def read_profile_csv(path: Path) -> np.ndarray:
    """Read an (N, 3) array of front-axle samples from ``path``.

    Raises:
        InputFileError: missing file, wrong header, non-numeric or non-finite values,
            positions that do not increase, or a rail beyond config/rail_bounds.yaml.
    """
    try:
        with path.open(encoding='utf-8') as stream:
            header = stream.readline().strip().split(',')
            if tuple(name.strip() for name in header) != INPUT_COLUMNS:
                raise InputFileError(f'{path}: header must be {",".join(INPUT_COLUMNS)}, '
                                     f'got {",".join(header)}')
            data = np.loadtxt(stream, delimiter=',', ndmin=2)
    except OSError as exc:
        raise InputFileError(f'{path}: cannot read: {exc.strerror}') from None
    except ValueError as exc:
        raise InputFileError(f'{path}: not numeric CSV: {exc}') from None
    if data.shape[0] == 0 or data.shape[1] != 3:
        raise InputFileError(f'{path}: needs rows of 3 values, got shape {data.shape}')
    if not np.all(np.isfinite(data)):
        row = int(np.argmax(~np.all(np.isfinite(data), axis=1))) + 2
        raise InputFileError(f'{path}: non-finite value at line {row}')
    if np.any(np.diff(data[:, 0]) <= 0):
        raise InputFileError(f'{path}: position_m must increase from row to row')
    problem = load_rail_bounds().problem(data[:, 0], data[:, 1:])
    if problem:
        raise InputFileError(f'{path}: no plausible rail: {problem} (config/rail_bounds.yaml)')
    return data


def write_outputs_csv(path: Path, result: RunResult, positions_m: np.ndarray) -> None:
    """Write a :class:`RunResult` and the front axle's positions as CSV (see the module
    docstring for the columns)."""
    columns = (['time_s', 'position_m'] + [f'hub_accel_{w}_m_per_s2' for w in WHEEL_NAMES]
               + [f'contact_force_{w}_n' for w in WHEEL_NAMES]
               + [f'contact_lost_{w}' for w in WHEEL_NAMES])
    table = np.column_stack([result.time_s, positions_m, result.hub_acceleration_m_per_s2,
                             result.contact_force_n, result.contact_lost.astype(float)])
    np.savetxt(path, table, delimiter=',', header=','.join(columns), comments='',
               fmt=['%.6f', '%.6f'] + ['%.10g'] * 16 + ['%d'] * 8)


def first_step_on_the_rail(positions_m: np.ndarray, span_m: float) -> int:
    """The first sample whose front-axle position has every axle, ``span_m`` behind it at the
    rear, on the profile.

    Raises:
        InputFileError: if the profile is not longer than the span.
    """
    first = int(np.searchsorted(positions_m, positions_m[0] + span_m))
    if first >= len(positions_m) - 1:
        raise InputFileError(f'the profile ({positions_m[-1] - positions_m[0]:.3g} m) must be '
                             f'longer than the axle span ({span_m:.3g} m): the run starts '
                             'with every axle on it')
    return first


def _simulate(arguments: argparse.Namespace) -> int:
    params, settings = simulation_from_arguments(arguments)
    samples = read_profile_csv(Path(arguments.input))
    span_m = float(trailing_distances_m(params).max())
    first = first_step_on_the_rail(samples[:, 0], span_m)
    rail = wheel_inputs_from_samples(params, samples[:, 0], samples[:, 1], samples[:, 2],
                                     kernel=kernel(settings.rail_reconstruction))[first:]
    simulator = VehicleSimulator(params=params, settings=settings)
    simulator.start_on_rail(rail[0])  # at rest on the rail under the 8 wheels
    started = time.perf_counter()
    result = simulator.run(rail)
    elapsed_s = time.perf_counter() - started
    write_outputs_csv(Path(arguments.output), result, samples[first:, 0])
    start_s = load_study().analysis_start_s
    try:
        settled = analysis_slice(result.time_s, start_s)
        statistics = f'statistics from {start_s:g} s (settling from rest, config/study.yaml ' \
                     'analysis_start_s)'
    except ConfigError:
        settled = slice(None)
        statistics = f'statistics of the whole run (shorter than the settling, {start_s:g} s)'
    accel = result.hub_acceleration_m_per_s2[settled]
    print(f'{len(rail)} steps ({result.time_s[-1]:.3f} s model time) in {elapsed_s:.3f} s; '
          f'Ks3 = {params.elastic_layer_stiffness_n_per_m:g} N/m, '
          f'{settings.contact_model.value} contact, {settings.integrator.value}, '
          f'{settings.substeps} sub-step(s), {settings.rail_reconstruction.value} rail')
    print(f'start: front axle at {samples[first, 0]:g} m, every axle on the profile (axle '
          f'span {span_m:g} m); {statistics}')
    print(f'{"wheel":14s} {"accel min":>10s} {"max":>10s} {"rms":>10s}  '
          f'{"force min":>10s} {"max":>10s}  lost steps')
    for index, wheel in enumerate(WHEEL_NAMES):
        column = accel[:, index]
        force = result.contact_force_n[settled, index]
        print(f'{wheel:14s} {column.min():10.4g} {column.max():10.4g} '
              f'{np.sqrt(np.mean(column ** 2)):10.4g}  {force.min():10.6g} {force.max():10.6g}'
              f'  {int(result.contact_lost[settled, index].sum())}')
    print(f'wrote {arguments.output}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``simulate``."""
    parser = command_parser(PROG, __doc__)
    parser.add_argument('input', help='front-axle irregularity CSV (position_m,left_m,right_m)')
    parser.add_argument('output', help='output CSV to write')
    add_vehicle_arguments(parser)
    add_simulation_arguments(parser)
    return run_cli(PROG, _simulate, parser, argv)


if __name__ == '__main__':
    raise SystemExit(main())
