"""Soak benchmark: the default graph in real time for an hour, each node's memory over time.

Starts recorder, simulator and generator as the graph benchmark does (bench_graph.py: own ROS
domain, ``full_run_parameters``, real-time pacing, the default recorded topics), with a stream
of ``--minutes`` of track, and samples each node's resident memory (``VmRSS`` of
``/proc/<pid>/status``) and CPU time every ``--sample-s``. Prints one row per ``--row-minutes``
(RSS of each node in MB, CPU % of one core over the row), then the simulator's final counters
(steps, skipped deadlines, dropped samples, lateness) and the bag's message counts from its
summary; each row also has the steps and skipped deadlines of its minutes (from the status).
Run it on a machine left alone: a busy one makes the real-time loop skip deadlines. Not part
of the suite (an hour of wall time); results in docs/benchmarks.md.

Usage: ``.venv/bin/python benchmarks/bench_soak.py [--minutes 60] [--row-minutes 10]``.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from bench_graph import cpu_seconds, FINAL_STATUS, StatusProbe

from railvib_ros.protocol import graph


def rss_mb(pid: int) -> float:
    """Resident set size (MB) of process ``pid``."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    raise ProcessLookupError(pid)


def soak(minutes: float, row_minutes: float, sample_s: float, work: Path) -> int:
    """Run the graph for ``minutes`` of track; print the rows and the end figures."""
    import rclpy
    from rosbags.highlevel import AnyReader

    from railvib_ros.harness.graph_runner import GraphRunner, wait_until

    bag = work / 'bag'
    track_s = 60.0 * minutes
    with GraphRunner(log_dir=work / 'logs') as runner:
        probe = StatusProbe(node=rclpy.create_node(
            f'bench_soak_probe_{os.getpid()}', context=runner.client_context(),
            start_parameter_services=False))
        probe.start()
        full_run = graph.full_run_parameters()
        procs = {graph.RECORDER_NODE: runner.start(graph.RECORDER_NODE,
                                                   parameters={'bag_path': str(bag)})}
        procs[graph.SIMULATOR_NODE] = runner.start(graph.SIMULATOR_NODE, parameters={
            'pacing': 'realtime', **full_run[graph.SIMULATOR_NODE]})
        procs[graph.TRACK_NODE] = runner.start(graph.TRACK_NODE, parameters={
            'duration_s': track_s, **full_run[graph.TRACK_NODE]})
        pids = {name: p.process.pid for name, p in procs.items()}
        wait_until(lambda: probe.steps() > 0, 60.0)
        names = list(pids)
        print('minute  ' + '  '.join(f'{n + " RSS MB":>24}' for n in names)
              + '  ' + '  '.join(f'{n + " CPU %":>24}' for n in names)
              + '  steps  skipped deadlines', flush=True)
        began = time.monotonic()
        last_cpu = {name: cpu_seconds(pid) for name, pid in pids.items()}
        last_row = began
        last_status = dict(probe.statuses[-1])
        row = 0
        rows = [(0.0, {name: rss_mb(pid) for name, pid in pids.items()})]
        print(f'{0.0:6.1f}  ' + '  '.join(f'{rows[0][1][n]:24.1f}' for n in names), flush=True)
        while probe.steps() < track_s * 1000 - 10 and time.monotonic() - began < track_s + 120:
            time.sleep(sample_s)
            now = time.monotonic()
            if now - last_row < 60.0 * row_minutes:
                continue
            row += 1
            rss = {name: rss_mb(pid) for name, pid in pids.items()}
            cpu = {name: cpu_seconds(pid) for name, pid in pids.items()}
            share = {name: 100 * (cpu[name] - last_cpu[name]) / (now - last_row)
                     for name in names}
            rows.append(((now - began) / 60.0, rss))
            status = dict(probe.statuses[-1])
            print(f'{(now - began) / 60.0:6.1f}  ' + '  '.join(f'{rss[n]:24.1f}' for n in names)
                  + '  ' + '  '.join(f'{share[n]:24.1f}' for n in names)
                  + f'  {status["steps"] - last_status["steps"]:6d}  '
                  + f'{status["skipped_deadlines"] - last_status["skipped_deadlines"]:6d}',
                  flush=True)
            last_status = status
            last_cpu, last_row = cpu, now
        time.sleep(1.0)
        end_rss = {name: rss_mb(pid) for name, pid in pids.items()}
        codes = runner.stop()
        stderr = {name: p.stderr() for name, p in procs.items()}
        probe.close()
    found = FINAL_STATUS.findall(stderr[graph.SIMULATOR_NODE])
    status = json.loads(found[-1]) if found else {}
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    print(f'exit codes {codes}; tracebacks: '
          f'{[n for n, text in stderr.items() if "Traceback" in text]}')
    print('simulator: ' + ', '.join(f'{key} {status.get(key)}' for key in (
        'steps', 'skipped_deadlines', 'dropped_samples', 'starvations', 'lateness_p99_s',
        'lateness_max_s')))
    print(f'bag: {counts}')
    first = rows[1][1] if len(rows) > 1 else rows[0][1]
    print('RSS growth after the first row (MB): ' + ', '.join(
        f'{n} {end_rss[n] - first[n]:+.1f}' for n in names))
    return 0 if all(code == 0 for code in codes.values()) else 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--minutes', type=float, default=60.0, help='track (and wall) minutes')
    parser.add_argument('--row-minutes', type=float, default=10.0, help='minutes per row')
    parser.add_argument('--sample-s', type=float, default=1.0, help='poll period (s)')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix='bench_soak_') as work:
        return soak(args.minutes, args.row_minutes, args.sample_s, Path(work))


if __name__ == '__main__':
    raise SystemExit(main())
