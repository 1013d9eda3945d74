"""Throughput probe: a 1 kHz wall-clock-locked publisher with the bag_recorder attached.

For each case, starts ``bag_recorder`` (railvib_ros.harness.graph_runner, own domain), then a
publisher process that steps a 1 kHz loop on absolute ``perf_counter`` deadlines (catch-up when
late, overruns counted) publishing (a) the aggregated step topic, or (b) the step topic plus the 16
typed per-wheel topics. Prints achieved rate, lateness p50/p99, overruns, CPU % of both processes,
and the messages per topic found in the bag against those published.

Usage: ``.venv/bin/python benchmarks/bench_dds.py [--seconds 10] [--cases events:step,...]``
(case = ``<executor>:<payload>[:<sleep>]``, executor events|single, payload step|typed, sleep
hybrid|plain). ``--publisher`` runs the publisher side (internal).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from railvib_ros.protocol import graph, step_record

PERIOD_S = 1e-3
SPIN_MARGIN_S = 200e-6
"""Hybrid sleep: ``time.sleep`` until this long (s) before the deadline, then busy-wait
(time.sleep overshoots by ~85 µs p50 / ~180 µs p99 here)."""
STALL_S = 10e-3
"""A step this late (s) starts a stall: the host deschedules this VM for 50-200 ms now and then,
even for a process doing nothing but sleep (see docs/benchmarks.md, "Timing on this machine")."""


def wait_until(deadline: float, hybrid: bool) -> None:
    """Return at ``deadline`` (perf_counter, s); hybrid: sleep, then busy-wait the margin."""
    remaining = deadline - time.perf_counter()
    if not hybrid:
        if remaining > 0:
            time.sleep(remaining)
        return
    if remaining > SPIN_MARGIN_S:
        time.sleep(remaining - SPIN_MARGIN_S)
    while time.perf_counter() < deadline:
        pass


def run_publisher(seconds: float, typed: bool, hybrid: bool) -> None:
    """Publisher process: print ``RUNNING``, step the loop, print one JSON line of stats."""
    import rclpy
    from geometry_msgs.msg import AccelStamped, WrenchStamped
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from railvib_ros.harness.graph_runner import wait_for_subscribers
    from railvib_ros.nodes.common import STREAM_QOS

    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    step_pub = node.create_publisher(Float64MultiArray, graph.STEP_TOPIC, STREAM_QOS)
    typed_pubs = []
    if typed:
        typed_pubs = [(node.create_publisher(AccelStamped, graph.hub_acceleration_topic(w),
                                             STREAM_QOS), AccelStamped(), w)
                      for w in graph.WHEELS]
        typed_pubs += [(node.create_publisher(WrenchStamped, graph.contact_force_topic(w),
                                              STREAM_QOS), WrenchStamped(), w)
                       for w in graph.WHEELS]
    for publisher in [step_pub] + [p for p, _, _ in typed_pubs]:
        wait_for_subscribers(publisher, 1, timeout_s=20.0)
    time.sleep(0.5)
    step = Float64MultiArray()
    step.layout.dim = [MultiArrayDimension(label=step_record.LAYOUT_LABEL,
                                           size=step_record.FIELD_COUNT,
                                           stride=step_record.FIELD_COUNT)]
    for _, msg, wheel in typed_pubs:
        msg.header.frame_id = wheel
    n_steps = int(round(seconds / PERIOD_S))
    lateness = [0.0] * n_steps
    overruns = 0
    print('RUNNING', flush=True)
    usage0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter() + 0.01
    for k in range(n_steps):
        deadline = t0 + k * PERIOD_S
        wait_until(deadline, hybrid)
        late = time.perf_counter() - deadline
        lateness[k] = late
        if late > PERIOD_S:
            overruns += 1
        sim_ns = k * 1_000_000
        step.data = [k * PERIOD_S, float(k), 2.4e9] + [0.1 * k] * 16 + [0.0]
        step_pub.publish(step)
        for publisher, msg, _ in typed_pubs:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(sim_ns, 1_000_000_000)
            if isinstance(msg, AccelStamped):
                msg.accel.linear.z = 0.1 * k
            else:
                msg.wrench.force.z = 0.1 * k
            publisher.publish(msg)
    wall = time.perf_counter() - t0
    usage1 = resource.getrusage(resource.RUSAGE_SELF)
    print('DONE', flush=True)
    cpu = (usage1.ru_utime + usage1.ru_stime - usage0.ru_utime - usage0.ru_stime) / wall
    stalls = sum(1 for k in range(1, n_steps) if lateness[k] > STALL_S >= lateness[k - 1])
    lateness.sort()
    print(json.dumps({
        'steps': n_steps, 'rate_hz': n_steps / wall, 'overruns': overruns,
        'stalls': stalls, 'late_p50_us': lateness[n_steps // 2] * 1e6,
        'late_p90_us': lateness[int(n_steps * 0.9)] * 1e6,
        'late_p99_us': lateness[int(n_steps * 0.99)] * 1e6,
        'late_max_us': lateness[-1] * 1e6, 'publisher_cpu_pct': 100 * cpu}), flush=True)
    time.sleep(1.0)  # let reliable delivery finish before the participant goes away
    node.destroy_node()
    rclpy.try_shutdown()


def cpu_seconds(pid: int) -> float:
    """Return user + system CPU time (s) of process ``pid`` from ``/proc/<pid>/stat``."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_case(executor: str, payload: str, sleep: str, seconds: float, work: Path) -> dict:
    """Run one case; return its stats (publisher, recorder CPU, per-topic bag counts)."""
    from rosbags.highlevel import AnyReader

    from railvib_ros.harness.graph_runner import GraphRunner

    bag = work / f'bag_{executor}_{payload}_{sleep}'
    with GraphRunner(log_dir=work / f'logs_{executor}_{payload}_{sleep}') as runner:
        recorder = runner.start(graph.RECORDER_NODE, parameters={
            'bag_path': str(bag), 'topics': [graph.STEP_TOPIC],
            'record_typed_topics': payload == 'typed', 'executor': executor})
        publisher = subprocess.Popen(
            [sys.executable, __file__, '--publisher', '--seconds', str(seconds), '--payload',
             payload, '--sleep', sleep], env=runner.env, stdout=subprocess.PIPE, text=True)
        assert publisher.stdout is not None
        assert publisher.stdout.readline().strip() == 'RUNNING'
        cpu0, t0 = cpu_seconds(recorder.process.pid), time.monotonic()
        assert publisher.stdout.readline().strip() == 'DONE'
        cpu1, t1 = cpu_seconds(recorder.process.pid), time.monotonic()
        stats = json.loads(publisher.stdout.readline())
        publisher.wait(timeout=30)
        codes = runner.stop()
    stats['recorder_cpu_pct'] = 100 * (cpu1 - cpu0) / (t1 - t0)
    stats['recorder_exit'] = codes[graph.RECORDER_NODE]
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    lost = {topic: stats['steps'] - count for topic, count in counts.items()}
    stats['lost_total'] = sum(lost.values())
    stats['lost_max_per_topic'] = max(lost.values())
    stats['topics'] = len(counts)
    return stats


def main() -> int:
    """Run the cases given on the command line and print one table row per case."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--cases', default='events:step,single:step,events:step:plain,'
                                           'events:typed,single:typed')
    parser.add_argument('--publisher', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--payload', default='step', help=argparse.SUPPRESS)
    parser.add_argument('--sleep', default='hybrid', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.publisher:
        run_publisher(args.seconds, args.payload == 'typed', args.sleep == 'hybrid')
        return 0
    columns = ('rate_hz', 'late_p50_us', 'late_p90_us', 'late_p99_us', 'late_max_us',
               'overruns', 'stalls',
               'publisher_cpu_pct', 'recorder_cpu_pct', 'topics', 'lost_total',
               'lost_max_per_topic', 'recorder_exit')
    print('case'.ljust(20) + ''.join(c.rjust(len(c) + 2) for c in columns))
    with tempfile.TemporaryDirectory(prefix='bench_dds_') as work:
        for index, case in enumerate(args.cases.split(',')):
            executor, payload, *rest = case.split(':')
            stats = run_case(executor, payload, rest[0] if rest else 'hybrid', args.seconds,
                             Path(work) / str(index))
            print(case.ljust(20) + ''.join(
                (f'{stats[c]:.1f}' if isinstance(stats[c], float) else str(stats[c]))
                .rjust(len(c) + 2) for c in columns), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
