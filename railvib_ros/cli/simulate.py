"""``railvib simulate``: run the model on a preset and a front-axle irregularity CSV; write
outputs.

The input CSV has a header and the columns ``position_m,left_m,right_m``: one row per 1 ms
output step, the track position of the front axle and the left/right rail heights there (m).
Trailing axles see the same profile at their own positions (level at the first sample's
height behind it); the run starts at rest in static equilibrium on the first rail heights.
Between samples the rail is continued by the configured reconstruction; it looks a few samples
ahead, so for the last steps the rail is continued smoothly past the last sample. The
output CSV has ``time_s`` and,
per wheel, ``hub_accel_<wheel>_m_per_s2``, ``contact_force_<wheel>_n`` and
``contact_lost_<wheel>`` (0/1).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from railvib_ros.cli.common import (
    add_simulation_arguments, add_vehicle_arguments, run_cli, simulation_from_arguments)
from railvib_ros.errors import InputFileError
from railvib_ros.model.assembly import WHEEL_NAMES
from railvib_ros.model.simulator import RunResult, VehicleSimulator
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.wheel_inputs import wheel_inputs_from_samples

__all__ = ['INPUT_COLUMNS', 'main', 'read_profile_csv', 'write_outputs_csv']

INPUT_COLUMNS = ('position_m', 'left_m', 'right_m')

PROG = 'railvib simulate'


def read_profile_csv(path: Path) -> np.ndarray:
    """Read an (N, 3) array of front-axle samples from ``path``.

    Raises:
        InputFileError: missing file, wrong header, non-numeric or non-finite values, or
            positions that do not increase.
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
    return data


def write_outputs_csv(path: Path, result: RunResult) -> None:
    """Write a :class:`RunResult` as CSV (see the module docstring for the columns)."""
    columns = (['time_s'] + [f'hub_accel_{w}_m_per_s2' for w in WHEEL_NAMES]
               + [f'contact_force_{w}_n' for w in WHEEL_NAMES]
               + [f'contact_lost_{w}' for w in WHEEL_NAMES])
    table = np.column_stack([result.time_s, result.hub_acceleration_m_per_s2,
                             result.contact_force_n, result.contact_lost.astype(float)])
    np.savetxt(path, table, delimiter=',', header=','.join(columns), comments='',
               fmt=['%.6f'] + ['%.10g'] * 16 + ['%d'] * 8)


def _simulate(arguments: argparse.Namespace) -> int:
    params, settings = simulation_from_arguments(arguments)
    samples = read_profile_csv(Path(arguments.input))
    rail = wheel_inputs_from_samples(params, samples[:, 0], samples[:, 1], samples[:, 2],
                                     rail=kernel(settings.rail_reconstruction))
    simulator = VehicleSimulator(params=params, settings=settings)
    simulator.start_on_rail(rail[0])  # at rest on the first rail heights, as the node does
    started = time.perf_counter()
    result = simulator.run(rail)
    elapsed_s = time.perf_counter() - started
    write_outputs_csv(Path(arguments.output), result)
    accel = result.hub_acceleration_m_per_s2
    print(f'{len(rail)} steps ({result.time_s[-1]:.3f} s model time) in {elapsed_s:.3f} s; '
          f'Ks3 = {params.elastic_layer_stiffness_n_per_m:g} N/m, '
          f'{settings.contact_model.value} contact, {settings.integrator.value}, '
          f'{settings.substeps} sub-step(s), {settings.rail_reconstruction.value} rail')
    print(f'{"wheel":14s} {"accel min":>10s} {"max":>10s} {"rms":>10s}  '
          f'{"force min":>10s} {"max":>10s}  lost steps')
    for index, wheel in enumerate(WHEEL_NAMES):
        column = accel[:, index]
        force = result.contact_force_n[:, index]
        print(f'{wheel:14s} {column.min():10.4g} {column.max():10.4g} '
              f'{np.sqrt(np.mean(column ** 2)):10.4g}  {force.min():10.6g} {force.max():10.6g}'
              f'  {int(result.contact_lost[:, index].sum())}')
    print(f'wrote {arguments.output}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``simulate``."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('input', help='front-axle irregularity CSV (position_m,left_m,right_m)')
    parser.add_argument('output', help='output CSV to write')
    add_vehicle_arguments(parser)
    add_simulation_arguments(parser)
    return run_cli(PROG, _simulate, parser, argv)


if __name__ == '__main__':
    raise SystemExit(main())
