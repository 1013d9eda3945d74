"""``railvib bag-repair``: make a bag readable after its recorder was killed (kill -9, power loss).

Example::

    bag_repair run_bag

Rebuilds the MCAP summary, footer and ``metadata.yaml`` from the records the recorder put on
disk (sqlite3: replays its write-ahead log), as ``ros2 bag reindex`` does; the file as found is
kept as ``<file>.before_repair``. A complete bag is left as it is. Prints the messages per
topic; errors print one line ``bag_repair: error: ...`` and return 2.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

from railvib_ros.cli.common import run_cli
from railvib_ros.recording import repair_bag, RepairReport

__all__ = ['build_parser', 'describe', 'main', 'PROG']

PROG = 'railvib bag-repair'


def describe(report: RepairReport) -> str:
    """One line: what the repair of ``report.path`` did and what the bag holds now."""
    counts = ', '.join(f'{topic}={count}' for topic, count in report.message_counts.items())
    if not report.repaired:
        return f'{report.path}: complete, left as it is ({counts})'
    torn = f', {report.discarded_bytes} bytes of a torn last record dropped' if (
        report.discarded_bytes) else ''
    return f'{report.path}: repaired {report.storage} bag{torn} ({counts})'


def _repair(arguments: argparse.Namespace) -> int:
    for path in arguments.bags:
        print(describe(repair_bag(Path(path))))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bags', nargs='+', help='rosbag2 bag directories')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``bag_repair``."""
    return run_cli(PROG, _repair, build_parser(), argv)


if __name__ == '__main__':
    raise SystemExit(main())
