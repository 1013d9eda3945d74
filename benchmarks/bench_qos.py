"""QoS benchmark: which subscribers keep every step through simulator stalls.

The generator and the simulator run in real time on the default presets (GraphRunner: own ROS
domain). Three subscriber processes listen to the step topic, each alone in its process like
``ros2 topic echo`` or ``ros2 bag record``, with the QoS a user is likely to pick:

- ``depth10``: reliable, keep last 10 — rclpy's default, what ``ros2 topic echo`` and
  ``ros2 bag record`` subscribe with;
- ``sensor_data``: best effort, keep last 5 (``qos_profile_sensor_data``);
- ``depth5000``: reliable, keep last 5 000 (the publishers' own depth, the bag recorder's).

Each subscriber runs alone beside the graph (one run each), or all three at once
(``--together``: three more processes competing for the two cores).

Every ``--stall-every-s`` the simulator is stopped (SIGSTOP) for ``--stall-s``, as a host stall
does; when it goes on it is that far behind the wall clock and catches up, at most
``max_catch_up_rate`` x real time. Each case runs once with the rate of config/nodes.yaml and
once with the limit lifted (1000 x: as fast as the loop goes, the behaviour before the limit).
Per case and subscriber: steps received of those published (the simulator's final count),
lost ones, and the longest run of lost steps.

Usage: ``.venv/bin/python benchmarks/bench_qos.py [--seconds 12] [--stall-s 0.3]
[--stall-every-s 2] [--rates 2,1000] [--subscribers depth10,...] [--together] [--typed 0]``.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from railvib_ros.protocol import graph
from railvib_ros.harness.graph_runner import GraphRunner

SIM, TRACK = graph.SIMULATOR_NODE, graph.TRACK_NODE
SUBSCRIBERS = ('depth10', 'sensor_data', 'depth5000')
FINAL_STATUS = re.compile(r'final status: (\{.*\})')


def subscriber_qos(name: str) -> Any:
    """The QoS profile of subscriber ``name`` (see the module docstring)."""
    from rclpy.qos import qos_profile_sensor_data, QoSProfile

    return {'depth10': QoSProfile(depth=10), 'sensor_data': qos_profile_sensor_data,
            'depth5000': QoSProfile(depth=5000)}[name]


def run_subscriber(name: str, out: Path) -> int:
    """Subscriber process: count step indices until SIGINT, then write them to ``out``."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_msgs.msg import Float64MultiArray

    from railvib_ros.nodes.readiness import ReadinessReporter

    rclpy.init()
    node = rclpy.create_node(f'qos_{name}')
    indices: list[int] = []
    node.create_subscription(Float64MultiArray, graph.STEP_TOPIC,
                             lambda message: indices.append(int(message.data[1])),
                             subscriber_qos(name))
    ReadinessReporter(node)  # the simulator's wait_for_nodes sees us matched
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    out.write_text(json.dumps(indices))
    return 0


def lost_runs(indices: np.ndarray, published: int) -> tuple[int, int]:
    """(steps of 1..published not received, the longest run of consecutive lost steps)."""
    received = np.zeros(published + 2, dtype=bool)
    received[0] = received[-1] = True
    received[indices[(indices >= 1) & (indices <= published)]] = True
    lost = np.flatnonzero(~received)
    if not len(lost):
        return 0, 0
    breaks = np.flatnonzero(np.diff(lost) > 1)
    lengths = np.diff(np.concatenate(([0], breaks + 1, [len(lost)])))
    return len(lost), int(lengths.max())


def run_case(rate: float, subscribers: list[str], args: argparse.Namespace,
             work: Path) -> dict[str, Any]:
    """One run at ``max_catch_up_rate`` = ``rate`` with ``subscribers``; their losses."""
    names = [f'qos_{name}' for name in subscribers]
    case = f'{rate:g}_{"_".join(subscribers)}'
    with GraphRunner(log_dir=work / f'logs_{case}') as runner:
        readers = {}
        for name in subscribers:
            out = work / f'{name}_{case}.json'
            readers[name] = (subprocess.Popen(
                [sys.executable, __file__, '--subscriber', name, '--out', str(out)],
                env=runner.env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL), out)
        simulator = runner.start(SIM, parameters={'max_catch_up_rate': rate,
                                                  'wait_for_nodes': names,
                                                  'publish_per_wheel': bool(args.typed)})
        runner.start(TRACK, parameters={'duration_s': args.seconds,
                                        'wait_for_nodes': [SIM]})
        # the stream starts once the subscribers are matched (simulator's wait_for_nodes)
        time.sleep(5.0)
        stalls = 0
        end = time.monotonic() + args.seconds - 1.0
        while time.monotonic() + args.stall_every_s < end:
            time.sleep(args.stall_every_s - args.stall_s)
            os.kill(simulator.process.pid, signal.SIGSTOP)
            time.sleep(args.stall_s)
            os.kill(simulator.process.pid, signal.SIGCONT)
            stalls += 1
        time.sleep(max(end - time.monotonic(), 0.0) + 4.0)  # the stream ends, readers drain
        for process, _ in readers.values():
            process.send_signal(signal.SIGINT)
            process.wait(timeout=20.0)
        assert runner.stop()[SIM] == 0, simulator.stderr()
        status = json.loads(FINAL_STATUS.findall(simulator.stderr())[-1])
    published = status['steps']
    result = {'rate': rate, 'stalls': stalls, 'published': published,
              'overruns': status['overruns'], 'skipped': status['skipped_deadlines'],
              'lateness_max_s': status['lateness_max_s']}
    for name, (_, out) in readers.items():
        indices = np.array(json.loads(out.read_text()), dtype=np.int64)
        lost, longest = lost_runs(indices, published)
        result[name] = {'received': int(len(np.unique(indices))), 'lost': lost,
                        'longest_lost_run': longest}
    return result


def main() -> int:
    """Run the cases and print one row per case and subscriber."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=12.0, help='track streamed (s)')
    parser.add_argument('--stall-s', type=float, default=0.3, help='SIGSTOP length (s)')
    parser.add_argument('--stall-every-s', type=float, default=2.0, help='stall period (s)')
    parser.add_argument('--rates', default='2,1000',
                        help='max_catch_up_rate values, comma-separated')
    parser.add_argument('--subscribers', default=','.join(SUBSCRIBERS),
                        help='subscriber processes, comma-separated, of ' + ', '.join(SUBSCRIBERS))
    parser.add_argument('--together', action='store_true',
                        help='all subscribers in one run (else one run each)')
    parser.add_argument('--typed', type=int, default=1,
                        help='1: the simulator publishes the typed per-wheel topics too')
    parser.add_argument('--subscriber', choices=SUBSCRIBERS, help=argparse.SUPPRESS)
    parser.add_argument('--out', type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    args.subscribers = args.subscribers.split(',')
    if args.subscriber:
        return run_subscriber(args.subscriber, args.out)
    print(f'{args.seconds:g} s real time, simulator stopped {args.stall_s:g} s every '
          f'{args.stall_every_s:g} s')
    print('| max_catch_up_rate | subscriber | running with | stalls | steps published | '
          'overruns | skipped | lost (longest run) |')
    print('| --- ' * 8 + '|')
    groups = [args.subscribers] if args.together else [[name] for name in args.subscribers]
    with tempfile.TemporaryDirectory(prefix='bench_qos_') as tmp:
        for rate in (float(value) for value in args.rates.split(',')):
            for group in groups:
                result = run_case(rate, group, args, Path(tmp))
                for name in group:
                    others = ', '.join(other for other in group if other != name) or '-'
                    cells = [f'{rate:g}', name, others, str(result['stalls']),
                             str(result['published']), str(result['overruns']),
                             str(result['skipped']),
                             f'{result[name]["lost"]} ({result[name]["longest_lost_run"]})']
                    print('| ' + ' | '.join(cells) + ' |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
