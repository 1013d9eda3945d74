"""Fault benchmark: kill -9 each node of a running graph and measure what the fault cost.

Every case runs the three node executables (GraphRunner: own ROS domain) in real time on the
default presets: recorder, simulator and a generator streaming ``--seconds`` of track once both
are ready. ``--fault-s`` into the run (by the recorder's step count) one node is killed with
SIGKILL; the generator and the simulator are started again 0.5 s later (a new stream; a
simulator joining the running stream); after a recorder kill the graph is stopped at once and
the bag repaired. Then the
graph runs to the end of the stream, is stopped with SIGINT and the bag is repaired
(``bag_repair``; a complete bag is left as it is) and read.

Per case: the steps in the bag, the steps lost (stream samples recorded but never simulated:
samples − steps − the reconstruction's look-ahead per segment), for the recorder kill the
share of the steps the simulator had published before the kill that the repaired bag holds,
the largest |hub acceleration| in the 2 s after the fault (bag receive time) against the
largest of the run without a fault, and how the bag marks the fault (stream segments,
simulator runs, bridged steps). Results: the README's fault table.

Usage: ``.venv/bin/python benchmarks/bench_faults.py [--seconds 8] [--fault-s 3] [--keep DIR]``.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from ruamel.yaml import YAML

from railvib_ros import graph
from railvib_ros.graph_runner import GraphRunner
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel
from railvib_ros.recording import repair_bag
from railvib_ros.step_record import decode_records

SIM, TRACK, RECORDER = graph.SIMULATOR_NODE, graph.TRACK_NODE, graph.RECORDER_NODE
CASES = ('none', TRACK, SIM, RECORDER)
RESTART_AFTER_S = 0.5
WINDOW_S = 2.0
LOOKAHEAD = kernel(load_vehicle_config().simulation.rail_reconstruction).lookahead
FINAL_STEPS = re.compile(r'final status: \{"steps": (\d+)')


def recorded_steps(bag: Path) -> int:
    """Step messages in the recorder's current metadata.yaml (kept current every 1 s)."""
    try:
        information = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())[
            'rosbag2_bagfile_information']
    except (OSError, TypeError, KeyError):
        return 0
    return sum(entry['message_count'] for entry in information['topics_with_message_count']
               if entry['topic_metadata']['name'] == graph.STEP_TOPIC)


def wait_for(condition: Any, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError('the graph did not get there in time')
        time.sleep(0.05)


def run_case(fault: str, work: Path, seconds: float, fault_s: float) -> dict[str, Any]:
    """One run with ``fault`` ('none' or the node killed); the bag's figures."""
    bag = work / f'bag_{fault}'
    track = {'duration_s': seconds, 'wait_for_nodes': [SIM, RECORDER]}
    simulated_before_kill = None
    with GraphRunner(log_dir=work / f'logs_{fault}') as runner:
        runner.start(RECORDER, parameters={'bag_path': str(bag)})
        runner.start(SIM)
        runner.start(TRACK, parameters=track)
        wait_for(lambda: recorded_steps(bag) >= fault_s * 1000, 60.0 + fault_s)
        fault_ns = time.time_ns()
        if fault != 'none':
            node = runner.nodes.pop(fault)
            os.kill(node.process.pid, signal.SIGKILL)
            node.process.wait()
            if fault == RECORDER:
                # what the simulator had published by the kill: its count when it stops right
                # after it (a few steps more: the share below is a lower bound)
                runner.stop()
                steps = FINAL_STEPS.search(runner.nodes[SIM].stderr())
                simulated_before_kill = int(steps.group(1)) if steps else None
            else:
                time.sleep(RESTART_AFTER_S)
                runner.start(fault, parameters=track if fault == TRACK else None)
        if fault != RECORDER:
            last = {'steps': -1, 'at': time.monotonic()}

            def settled() -> bool:  # no new step for 2 s: the stream has ended
                steps = recorded_steps(bag)
                if steps != last['steps']:
                    last.update(steps=steps, at=time.monotonic())
                return time.monotonic() - last['at'] > 2.5

            wait_for(settled, 60.0 + 2 * seconds)
            runner.stop()
    report = repair_bag(bag)
    rows, stamps, samples = [], [], 0
    with AnyReader([bag]) as reader:
        for connection, stamp_ns, data in reader.messages():
            message = reader.deserialize(data, connection.msgtype)
            if connection.topic == graph.STEP_TOPIC:
                rows.append(np.array(message.data))
                stamps.append(stamp_ns)
            elif connection.topic == graph.IRREGULARITY_TOPIC:
                samples += len(message.data) // 4
    records = decode_records(np.array(rows))
    stamps_ns = np.array(stamps)
    runs = len(np.unique(records.run_id))
    segments = sum(len(np.unique(records.segment[records.run_id == run]))
                   for run in np.unique(records.run_id))
    peak = np.abs(records.hub_acceleration_m_per_s2).max(axis=1)
    after = (stamps_ns >= fault_ns) & (stamps_ns < fault_ns + WINDOW_S * 1e9)
    return {
        'fault': fault, 'steps': records.step_index.size, 'samples': samples,
        'lost': samples - records.step_index.size - LOOKAHEAD * segments,
        'repaired': report.repaired, 'simulated_before_kill': simulated_before_kill,
        'peak_after_m_per_s2': float(peak[after].max()) if after.any() else float('nan'),
        'peak_m_per_s2': float(peak.max()), 'runs': runs, 'segments': segments,
        'bridged': int(records.bridged.sum())}


def main() -> int:
    """Run every case and print the table (markdown)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=8.0, help='track streamed (s)')
    parser.add_argument('--fault-s', type=float, default=3.0, help='fault after this (s)')
    parser.add_argument('--keep', type=Path, help='keep bags and logs here')
    arguments = parser.parse_args()
    work = arguments.keep or Path(tempfile.mkdtemp(prefix='bench_faults_'))
    work.mkdir(parents=True, exist_ok=True)
    results = [run_case(fault, work, arguments.seconds, arguments.fault_s) for fault in CASES]
    reference = results[0]['peak_m_per_s2']
    print(f'{arguments.seconds:g} s of track, fault at {arguments.fault_s:g} s; largest |hub '
          f'acceleration| of the run without a fault {reference:.3g} m/s²\n')
    print('| kill -9 of | steps in bag | steps lost | readable after repair | max |a_hub| '
          '2 s after (× no-fault max) | marked as |')
    print('|---|---|---|---|---|---|')
    for result in results:
        readable = ('complete' if not result['repaired'] else 'repaired') + (
            f', {result["steps"] / result["simulated_before_kill"]:.1%} of the steps '
            'published before the kill' if result['simulated_before_kill'] else '')
        marked = (f'{result["runs"]} simulator run(s), {result["segments"]} segment(s), '
                  f'{result["bridged"]} bridged step(s)')
        print(f'| {result["fault"]} | {result["steps"]} | {result["lost"]} | {readable} | '
              f'{result["peak_after_m_per_s2"]:.3g} m/s² '
              f'({result["peak_after_m_per_s2"] / reference:.2f}) | {marked} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
