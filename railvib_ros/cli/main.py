"""``railvib``: the offline commands of railvib_ros behind one name.

Example::

    railvib simulate --help
    railvib analyze my_bag

The three nodes keep their own executables (``ros2 run railvib_ros vehicle_simulator``); on a
ROS 2 install this command is ``ros2 run railvib_ros railvib <command>`` as well.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import NamedTuple, Sequence

__all__ = ['COMMANDS', 'main', 'PROG']

PROG = 'railvib'


class Command(NamedTuple):
    """One subcommand: the module whose ``main(argv)`` runs it, and a line of help."""

    module: str
    summary: str


COMMANDS: dict[str, Command] = {
    'model-info': Command('model_info', "a preset's contact load, deflections and modes"),
    'simulate': Command('simulate', 'the model on an irregularity CSV; outputs to CSV'),
    'track-profile': Command('track_profile', 'a synthesised rail profile (CSV) and its PSD'),
    'sweep': Command('sweep', "the paper's stiffness study and its report"),
    'design-study': Command('design_study', 'the elastic-layer design study with seed scatter'),
    'defect-check': Command('defect_check', 'force through V-shaped defects vs closed forms'),
    'p2-check': Command('p2_check', 'the P2 force on a track support vs Jenkins et al.'),
    'analyze': Command('analyze', "the paper's metrics from a recorded bag"),
    'bag-repair': Command('bag_repair', 'make a bag readable after its recorder was killed'),
    'demo': Command('demo', 'the graph end to end: stream, simulate, record, summarise'),
}


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``railvib <command> [arguments]``."""
    width = max(map(len, COMMANDS))
    parser = argparse.ArgumentParser(
        prog=PROG, description=__doc__.split('\n\n')[0].strip('`'),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='commands:\n' + '\n'.join(f'  {name:{width}s}  {command.summary}'
                                         for name, command in COMMANDS.items())
        + f'\n\n{PROG} <command> --help: the options of a command')
    parser.add_argument('command', choices=COMMANDS, metavar='command')
    parser.add_argument('arguments', nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``railvib``: run the subcommand with the rest of the arguments."""
    arguments = build_parser().parse_args(sys.argv[1:] if argv is None else list(argv))
    module = importlib.import_module(f'railvib_ros.cli.{COMMANDS[arguments.command].module}')
    return module.main(arguments.arguments)


if __name__ == '__main__':
    raise SystemExit(main())
