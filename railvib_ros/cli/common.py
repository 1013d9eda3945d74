"""Shared plumbing of the command-line tools: one-line errors, logging, preset selection."""
from __future__ import annotations

import argparse
import logging
import math
import sys
from typing import Callable, Sequence

from railvib_ros.errors import ConfigError, RailvibError
from railvib_ros.model.parameters import (
    ContactModel, Integrator, SimulationSettings, VehicleParameters)
from railvib_ros.model.reconstruction import Reconstruction
from railvib_ros.model.presets import load_vehicle_config

__all__ = ['add_simulation_arguments', 'add_vehicle_arguments', 'integer_list', 'name_list',
           'positive_float_list', 'run_cli', 'simulation_from_arguments']


def positive_float_list(text: str) -> list[float]:
    """An option's comma-separated numbers, each finite and > 0 (argparse ``type``)."""
    try:
        values = [float(item) for item in text.split(',') if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a comma-separated list of numbers: {text!r}')
    if not values or any(not math.isfinite(v) or v <= 0 for v in values):
        raise argparse.ArgumentTypeError(f'need numbers > 0: {text!r}')
    return values


def name_list(text: str) -> list[str]:
    """An option's comma-separated names, blanks dropped (argparse ``type``)."""
    return [item.strip() for item in text.split(',') if item.strip()]


def integer_list(text: str) -> list[int]:
    """An option's comma-separated integers (argparse ``type``)."""
    try:
        return [int(item) for item in text.split(',') if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a comma-separated list of integers: {text!r}')


def run_cli(name: str, body: Callable[[argparse.Namespace], int],
            parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> int:
    """Parse ``argv`` and run ``body``; a :class:`RailvibError` prints one line, returns 2."""
    logging.basicConfig(level=logging.WARNING, format=f'{name}: %(levelname)s: %(message)s')
    arguments = parser.parse_args(argv)
    try:
        return body(arguments)
    except RailvibError as error:
        print(f'{name}: error: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # output piped into head & co.: not an error
        sys.stderr.close()
        return 0


def add_vehicle_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--config``, ``--preset`` and ``--track-support`` (vehicle.yaml and names in it)."""
    parser.add_argument('--config', help='vehicle YAML file (default: the package\'s own)')
    parser.add_argument('--preset', help='vehicle preset name (default: default_preset)')
    parser.add_argument('--track-support', help='the track under each wheel, a name of '
                        'track_supports (default: default_track_support, a rigid track)')


def add_simulation_arguments(parser: argparse.ArgumentParser) -> None:
    """Add overrides of the simulation settings and of the elastic layer."""
    parser.add_argument('--ks3', type=float, metavar='N_PER_M',
                        help='elastic-layer stiffness Ks3 (N/m; default: the preset\'s)')
    parser.add_argument('--cs3', type=float, metavar='N_S_PER_M',
                        help='elastic-layer damping Cs3 (N·s/m; default: the preset\'s)')
    parser.add_argument('--scheme', help='named scheme of vehicle.yaml (e.g. paper: the '
                        'paper\'s Newmark on a linearly held rail; default: the accurate one)')
    parser.add_argument('--substeps', type=int, help='Newmark sub-steps per 1 ms output step')
    parser.add_argument('--contact', choices=[m.value for m in ContactModel],
                        help='contact model (default: from vehicle.yaml)')
    parser.add_argument('--integrator', choices=[i.value for i in Integrator],
                        help='integrator (default: from vehicle.yaml)')
    parser.add_argument('--rail-reconstruction', choices=[r.value for r in Reconstruction],
                        help='the rail between its samples (default: from vehicle.yaml)')


def simulation_from_arguments(arguments: argparse.Namespace) -> tuple[
        VehicleParameters, SimulationSettings]:
    """Return the chosen preset and settings with the command-line overrides applied.

    Raises:
        ConfigError: for a bad config file, preset or override.
    """
    config = load_vehicle_config(arguments.config)
    params = config.preset(arguments.preset,
                           track_support=arguments.track_support).with_elastic_layer(
        stiffness_n_per_m=arguments.ks3, damping_n_s_per_m=arguments.cs3)
    if params.elastic_layer_stiffness_n_per_m <= 0 or params.elastic_layer_damping_n_s_per_m < 0:
        raise ConfigError('--ks3 must be > 0 and --cs3 >= 0')
    if arguments.substeps is not None and arguments.substeps < 1:
        raise ConfigError(f'--substeps must be >= 1, got {arguments.substeps}')
    return params, config.settings(scheme=arguments.scheme, substeps=arguments.substeps,
                                   contact_model=arguments.contact,
                                   integrator=arguments.integrator,
                                   rail_reconstruction=arguments.rail_reconstruction)
