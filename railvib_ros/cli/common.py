"""Shared plumbing of the command-line tools: one-line errors, logging, preset selection,
the option defaults of ``config/commands.yaml`` (not a command: the commands import it, never
each other)."""
from __future__ import annotations

import argparse
import logging
import sys
from typing import Any, Callable, Mapping, Sequence

from railvib_ros.analysis.grid import name_list as config_names
from railvib_ros.config import (
    check_keys, config_path, Field, finite_positive, load_yaml, non_negative, validate)
from railvib_ros.errors import ConfigError, ParameterRangeError, RailvibError
from railvib_ros.model.parameters import (
    ContactModel, Integrator, SimulationSettings, VehicleParameters)
from railvib_ros.model.reconstruction import Reconstruction
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.recording import RepairReport

__all__ = ['add_check_arguments', 'add_simulation_arguments', 'add_vehicle_arguments',
           'command_defaults', 'command_parser', 'COMMANDS_FILE', 'describe_repair',
           'fill_defaults', 'integer_list', 'name_list', 'positive_float_list', 'run_cli',
           'simulation_from_arguments']

COMMANDS_FILE = 'commands.yaml'


def command_parser(prog: str, description: str | None) -> argparse.ArgumentParser:
    """A command's parser, its help the module docstring ``description`` as written."""
    return argparse.ArgumentParser(prog=prog, description=description,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)


def positive_float_list(text: str) -> list[float]:
    """An option's comma-separated numbers, each finite and > 0 (argparse ``type``)."""
    try:
        values = [float(item) for item in text.split(',') if item.strip()]
    except ValueError:
        values = []
    if not values:
        raise argparse.ArgumentTypeError(f'not a comma-separated list of numbers: {text!r}')
    try:
        return [finite_positive('each value', value) for value in values]
    except ParameterRangeError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def command_defaults(command: str, schema: Mapping[str, Field], *,
                     names: Sequence[str] = ()) -> dict[str, Any]:
    """``command``'s section of ``config/commands.yaml``: its keys are the options' ``dest``,
    checked by ``schema`` (``names``: lists of names).

    Raises:
        ConfigError: one line naming the file and the key.
    """
    source = config_path(COMMANDS_FILE)
    data = load_yaml(source)
    if command not in data:
        raise ConfigError(f'{source}: {command}: missing key')
    where = f'{source}: {command}'
    check_keys(data[command], tuple(schema) + tuple(names), source=where)
    defaults = validate({key: data[command][key] for key in schema}, schema, source=where)
    defaults.update({key: list(config_names(where, key, data[command][key], 'names'))
                     for key in names})
    return defaults


def fill_defaults(arguments: argparse.Namespace, command: str, schema: Mapping[str, Field], *,
                  names: Sequence[str] = ()) -> None:
    """Set every option of ``arguments`` left unset (None, or not an option) to
    ``command``'s default (:func:`command_defaults`).

    Raises:
        ConfigError: as :func:`command_defaults`.
    """
    for key, value in command_defaults(command, schema, names=names).items():
        if getattr(arguments, key, None) is None:
            setattr(arguments, key, value)


def describe_repair(report: RepairReport) -> str:
    """One line: what the repair of ``report.path`` did and what the bag holds now."""
    counts = ', '.join(f'{topic}={count}' for topic, count in report.message_counts.items())
    if not report.repaired:
        return f'{report.path}: complete, left as it is ({counts})'
    torn = f', {report.discarded_bytes} bytes of a torn last record dropped' if (
        report.discarded_bytes) else ''
    return f'{report.path}: repaired {report.storage} bag{torn} ({counts})'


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


def add_check_arguments(parser: argparse.ArgumentParser, output_dir: str) -> None:
    """Add a check command's ``--output-dir`` (default ``output_dir``) and the options of
    :func:`add_vehicle_arguments` and :func:`add_simulation_arguments`."""
    parser.add_argument('--output-dir', default=output_dir,
                        help='where the figure and the table go')
    add_vehicle_arguments(parser)
    add_simulation_arguments(parser)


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
    finite_positive('--ks3', params.elastic_layer_stiffness_n_per_m)
    damping_n_s_per_m = params.elastic_layer_damping_n_s_per_m
    damping_problem = non_negative(damping_n_s_per_m)
    if damping_problem:
        raise ConfigError(f'--cs3 {damping_problem} (got {damping_n_s_per_m!r})')
    if arguments.substeps is not None and arguments.substeps < 1:
        raise ConfigError(f'--substeps must be >= 1, got {arguments.substeps}')
    return params, config.settings(scheme=arguments.scheme, substeps=arguments.substeps,
                                   contact_model=arguments.contact,
                                   integrator=arguments.integrator,
                                   rail_reconstruction=arguments.rail_reconstruction)
