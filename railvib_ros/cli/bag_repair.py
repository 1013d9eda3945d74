"""``railvib bag-repair``: make a bag readable after its recorder was killed (kill -9, power loss).

Example::

    bag_repair run_bag

Rebuilds the MCAP summary, footer and ``metadata.yaml`` from the records the recorder put on
disk (sqlite3: replays its write-ahead log), as ``ros2 bag reindex`` does; the file as found is
kept as ``<file>.before_repair``. A complete bag is left as it is. ``--output DIR`` repairs a
copy in DIR instead (a bag on a full disk). Prints the messages per topic; errors print one
line ``bag_repair: error: ...`` and return 2.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

from railvib_ros.cli.common import command_parser, describe_repair, run_cli
from railvib_ros.errors import InputFileError
from railvib_ros.recording import repair_bag

__all__ = ['build_parser', 'main', 'PROG']

PROG = 'railvib bag-repair'


def _repair(arguments: argparse.Namespace) -> int:
    if arguments.output and len(arguments.bags) != 1:
        raise InputFileError('--output takes one bag')
    output = Path(arguments.output) if arguments.output else None
    for path in arguments.bags:
        print(describe_repair(repair_bag(Path(path), output=output)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    parser = command_parser(PROG, __doc__)
    parser.add_argument('bags', nargs='+', help='rosbag2 bag directories')
    parser.add_argument('--output', help='repair a copy of the (one) bag in this new directory '
                        '(the bag itself is left as it is)')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``bag_repair``."""
    return run_cli(PROG, _repair, build_parser(), argv)


if __name__ == '__main__':
    raise SystemExit(main())
