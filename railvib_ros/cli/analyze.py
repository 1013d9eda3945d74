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
whose recorder was killed readable (as ``bag_repair``). The work is
:func:`railvib_ros.analysis.bag_summary.write_bag_analysis`. Errors print one line
``analyze: error: ...`` and return 2.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

from railvib_ros.analysis.bag import STEP_TOPIC
from railvib_ros.analysis.bag_summary import write_bag_analysis
from railvib_ros.cli.common import command_parser, describe_repair, run_cli
from railvib_ros.recording import repair_bag

__all__ = ['build_parser', 'main', 'PROG']

PROG = 'railvib analyze'


def _analyze(arguments: argparse.Namespace) -> int:
    if arguments.repair:
        print(describe_repair(repair_bag(Path(arguments.bag))))
    print('\n'.join(write_bag_analysis(
        arguments.bag, Path(arguments.output_dir), topic=arguments.topic,
        vehicle_config=arguments.config, preset=arguments.preset, window_s=arguments.window_s,
        figures=not arguments.no_figures)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    parser = command_parser(PROG, __doc__)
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
