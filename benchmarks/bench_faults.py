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
samples − steps − the reconstruction's look-ahead at the end of each simulator run), for the
recorder kill the share of the steps the simulator had published before the kill (the last a
probe node had received) that the repaired bag holds,
the largest |hub acceleration| in the 2 s from the first step recorded after the fault (bag
receive time; none after a recorder kill) against the
largest of the run without a fault, and how the bag marks the fault (stream segments,
simulator runs, bridged steps). Results: docs/ros_graph.md, "Faults".

With ``--start-runs N`` it also starts the three nodes at once, no wait between the starts, in
each of the 6 orders N times (the repetitions of
``test/nodes/test_faults.py::test_started_at_once_in_any_order…``, run once per order in the
suite, ``-m stress`` for all 10): ``--start-stream-s`` of track each time, and per order the
runs whose bag holds every step from step 1 and every chunk from sample 0, and the time from
the first start until the recorder had them all.

Two faults of the graph that are not a kill: a second generator started at ``--fault-s`` on
the same topic (the newest stream is followed, the simulator reports ``other_generators``),
and Ks3 set alternately to 1e7 and 1e10 N/m every 0.1 s, 30 times, through the parameter
service (each change ramped at the stated pace per decade). The stream's own faults (bad,
implausible, oversized chunks, bursts) are the corpus's, through the node's runtime:
test/runtime/test_fault_corpus.py.

Usage: ``.venv/bin/python benchmarks/bench_faults.py [--seconds 8] [--fault-s 3] [--keep DIR]
[--cases none,...] [--start-runs 10] [--start-stream-s 0.3] [--only-start-orders]``.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import signal
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from bench_graph import FINAL_STATUS
from rosbags.highlevel import AnyReader

from railvib_ros.protocol import graph
from railvib_ros.harness.graph_runner import GraphRunner, Spinner, wait_until
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel
from railvib_ros.recording import recorded_counts, repair_bag
from railvib_ros.protocol.step_record import decode_records

SIM, TRACK, RECORDER = graph.SIMULATOR_NODE, graph.TRACK_NODE, graph.RECORDER_NODE
SECOND_GENERATOR, KS3_TOGGLED = 'second generator', 'Ks3 toggled'
CASES = ('none', TRACK, SIM, RECORDER, SECOND_GENERATOR, KS3_TOGGLED)
KILLED = (TRACK, SIM, RECORDER)
TOGGLE_PERIOD_S, TOGGLES = 0.1, 30
TOGGLE_KS3_N_PER_M = (1.0e7, 1.0e10)
"""Ks3 toggled: set alternately to the ends of the physical preset's range every 0.1 s, 30
times (1e2 <-> 1e10, the issue's case, is refused now)."""
RESTART_AFTER_S = 0.5
WINDOW_S = 2.0
LOOKAHEAD = kernel(load_vehicle_config().simulation.rail_reconstruction).lookahead
SETTLE_S = 5.0
"""After a restart, the graph runs at least this long (s) before the end of the stream is
looked for (a new node takes 1-3 s to start)."""


class StepProbe:
    """An rclpy node of this process keeping the index of the last step record it received."""

    def __init__(self, context: Any) -> None:
        import rclpy
        from std_msgs.msg import Float64MultiArray

        from railvib_ros.nodes.common import STREAM_QOS

        self.last_step = 0
        self._node = rclpy.create_node('bench_faults_probe', context=context)
        self._node.create_subscription(Float64MultiArray, graph.STEP_TOPIC, self._on_step,
                                       STREAM_QOS)
        self._spinner = Spinner(self._node, poll_s=0.05)

    def _on_step(self, message: Any) -> None:
        self.last_step = int(message.data[1])

    def close(self) -> None:
        """Stop spinning and destroy the node."""
        self._spinner.close()
        self._node.destroy_node()


class ParameterSetter:
    """A persistent client of the simulator's ``set_parameters`` service (one discovery)."""

    def __init__(self, context: Any) -> None:
        import rclpy
        from rcl_interfaces.srv import SetParameters

        from rclpy.executors import SingleThreadedExecutor

        self._node = rclpy.create_node('bench_faults_setter', context=context,
                                       start_parameter_services=False)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self._node)
        self._client = self._node.create_client(SetParameters, f'/{SIM}/set_parameters')
        if not self._client.wait_for_service(timeout_sec=30.0):
            raise TimeoutError(f'/{SIM}/set_parameters not available')
        self.refused: list[str] = []

    def set(self, name: str, value: float) -> None:
        """Set one double parameter; a refusal's reason is kept in :attr:`refused`."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        request = SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()])
        future = self._client.call_async(request)
        self._executor.spin_until_future_complete(future, timeout_sec=10.0)
        result = future.result()
        if result is None or not result.results[0].successful:
            self.refused.append(result.results[0].reason if result else 'no answer')

    def close(self) -> None:
        """Destroy the node."""
        self._executor.shutdown()
        self._node.destroy_node()


def recorded_steps(bag: Path) -> int:
    """Step messages in the recorder's current metadata.yaml (kept current every 1 s)."""
    return recorded_counts(bag).get(graph.STEP_TOPIC, 0)


def run_case(fault: str, work: Path, seconds: float, fault_s: float) -> dict[str, Any]:
    """One run with ``fault`` ('none' or the node killed); the bag's figures."""
    bag = work / f'bag_{fault}'
    full_run = graph.full_run_parameters()
    track = {'duration_s': seconds, **full_run[TRACK]}
    simulated_before_kill = None
    refused: list[str] = []
    with GraphRunner(log_dir=work / f'logs_{fault}') as runner:
        probe = StepProbe(runner.client_context())
        runner.start(RECORDER, parameters={'bag_path': str(bag)})
        runner.start(SIM, parameters=full_run[SIM])
        runner.start(TRACK, parameters=track)
        wait_until(lambda: recorded_steps(bag) >= fault_s * 1000, 60.0 + fault_s)
        fault_ns = time.time_ns()
        if fault == SECOND_GENERATOR:
            # the same executable once more, its stream on the graph's topic, at once
            runner.start(TRACK, namespace='/second', parameters={
                **track, 'wait_for_nodes': []},
                ros_args=['-r', f'{graph.relative(graph.IRREGULARITY_TOPIC)}:='
                                f'{graph.IRREGULARITY_TOPIC}'])
        elif fault == KS3_TOGGLED:
            setter = ParameterSetter(runner.client_context())
            for number in range(TOGGLES):
                setter.set(graph.STIFFNESS_PARAMETER, TOGGLE_KS3_N_PER_M[number % 2])
                time.sleep(TOGGLE_PERIOD_S)
            refused = setter.refused
            setter.close()
        elif fault != 'none':
            node = runner.nodes.pop(fault)
            os.kill(node.process.pid, signal.SIGKILL)
            # the simulator's last step the probe had (an upper bound of what reached the
            # recorder, which lags the probe a little)
            simulated_before_kill = probe.last_step
            node.process.wait()
            if fault == RECORDER:
                runner.stop()
            else:
                time.sleep(RESTART_AFTER_S)
                runner.start(fault, parameters=track if fault == TRACK else full_run[SIM])
        if fault != RECORDER:
            last = {'steps': -1, 'at': time.monotonic()}
            earliest = time.monotonic() + SETTLE_S

            def settled() -> bool:  # no new step for 2.5 s: the stream has ended
                steps = recorded_steps(bag)
                if steps != last['steps']:
                    last.update(steps=steps, at=time.monotonic())
                return time.monotonic() > earliest and time.monotonic() - last['at'] > 2.5

            wait_until(settled, 60.0 + 2 * seconds)
            runner.stop()
        probe.close()
        statuses = FINAL_STATUS.findall(runner.nodes[SIM].stderr()) if SIM in runner.nodes else []
    final = json.loads(statuses[-1]) if statuses else {}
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
    # the window opens with the first step recorded after the fault (a restarted simulator
    # takes a few seconds to start)
    later = stamps_ns[stamps_ns >= fault_ns]
    opens_ns = later.min() if later.size else fault_ns
    after = (stamps_ns >= opens_ns) & (stamps_ns < opens_ns + WINDOW_S * 1e9)
    steps = records.step_index.size
    return {
        'fault': fault, 'steps': steps, 'samples': samples,
        # a segment that a new one follows ends with its look-ahead steps continued; the last
        # of each run ends the stream and its look-ahead samples end no step
        'lost': (simulated_before_kill - steps if fault == RECORDER
                 else samples - steps - LOOKAHEAD * runs),
        'repaired': report.repaired,
        'simulated_before_kill': simulated_before_kill if fault == RECORDER else None,
        'peak_after_m_per_s2': float(peak[after].max()) if after.any() else float('nan'),
        'peak_m_per_s2': float(peak.max()), 'runs': runs, 'segments': segments,
        'bridged': int(records.bridged.sum()), 'refused': refused,
        'other_generators': final.get('other_generators', 0),
        'stiffness_range_n_per_m': (float(records.stiffness_n_per_m.min()),
                                    float(records.stiffness_n_per_m.max()))}


def first_stream_samples(bag: Path) -> list[int]:
    """The first sample index of every recorded irregularity chunk, in order."""
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == graph.IRREGULARITY_TOPIC]
        return [int(reader.deserialize(data, c.msgtype).data[0])
                for c, _, data in reader.messages(connections=connections)]


def start_order_run(order: tuple[str, ...], work: Path, stream_s: float) -> float | None:
    """The three nodes started at once in ``order``; the seconds from the first start until the
    recorder had the whole stream, or None if the bag lacks a step or a chunk (or a node
    failed)."""
    bag = work / 'bag'
    full_run = graph.full_run_parameters()
    steps = int(round(stream_s * 1000))  # the default preset's 1 kHz; every sample a step
    chunk = full_run[TRACK].get('chunk_samples', graph_chunk_samples())
    chunks = -(-steps // chunk)
    parameters = {RECORDER: {'bag_path': str(bag)}, SIM: full_run[SIM],
                  TRACK: {'duration_s': stream_s, **full_run[TRACK]}}
    with GraphRunner(log_dir=work / 'logs') as runner:
        started = time.monotonic()
        for name in order:
            runner.start(name, parameters=parameters[name])
        try:
            wait_until(lambda: recorded_steps(bag) >= steps and recorded_counts(bag).get(
                graph.IRREGULARITY_TOPIC, 0) >= chunks, 60.0)
        except TimeoutError:
            runner.stop()
            return None
        took_s = time.monotonic() - started
        codes = runner.stop()
    if set(codes.values()) != {0}:
        return None
    with AnyReader([bag]) as reader:
        rows = [np.array(reader.deserialize(data, c.msgtype).data)
                for c, _, data in reader.messages()
                if c.topic == graph.STEP_TOPIC]
    indices = decode_records(np.array(rows)).step_index
    whole = (np.array_equal(indices, np.arange(1, steps + 1))
             and first_stream_samples(bag) == list(range(0, steps, chunk)))
    return took_s if whole else None


def graph_chunk_samples() -> int:
    """The generator's chunk_samples of config/nodes.yaml."""
    from railvib_ros.nodes.parameters import node_defaults

    return int(node_defaults(TRACK)['chunk_samples'])


def start_orders(work: Path, runs: int, stream_s: float) -> None:
    """Each start order ``runs`` times; print the table (markdown)."""
    print(f'\n{runs} start(s) per order, {stream_s:g} s of track each\n')
    print('| start order | whole bags | time to the whole stream recorded, median (max) |')
    print('|---|---|---|')
    for order in itertools.permutations((RECORDER, SIM, TRACK)):
        label = '-'.join(order)
        times = [start_order_run(order, work / f'start_{label}_{run}', stream_s)
                 for run in range(runs)]
        done = [t for t in times if t is not None]
        spread = f'{np.median(done):.2f} s ({max(done):.2f} s)' if done else '-'
        print(f'| {label} | {len(done)}/{runs} | {spread} |')


def main() -> int:
    """Run every case and print the table (markdown)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=8.0, help='track streamed (s)')
    parser.add_argument('--fault-s', type=float, default=3.0, help='fault after this (s)')
    parser.add_argument('--keep', type=Path, help='keep bags and logs here')
    parser.add_argument('--cases', default=','.join(CASES),
                        help=f'comma-separated, of: {", ".join(CASES)} (none always runs)')
    parser.add_argument('--start-runs', type=int, default=0,
                        help='also start the nodes at once in each order this many times')
    parser.add_argument('--start-stream-s', type=float, default=0.3,
                        help='track streamed per start-order run (s)')
    parser.add_argument('--only-start-orders', action='store_true',
                        help='only the start orders (--start-runs, default 10)')
    arguments = parser.parse_args()
    work = arguments.keep or Path(tempfile.mkdtemp(prefix='bench_faults_'))
    work.mkdir(parents=True, exist_ok=True)
    if arguments.only_start_orders:
        start_orders(work, arguments.start_runs or 10, arguments.start_stream_s)
        return 0
    chosen = ['none'] + [case for case in CASES[1:] if case in arguments.cases.split(',')]
    results = [run_case(fault, work, arguments.seconds, arguments.fault_s) for fault in chosen]
    reference = results[0]['peak_m_per_s2']
    print(f'{arguments.seconds:g} s of track, fault at {arguments.fault_s:g} s; largest |hub '
          f'acceleration| of the run without a fault {reference:.3g} m/s²\n')
    print('| fault | steps in bag | steps lost | readable after repair | max \\|a_hub\\| '
          '2 s after (× no-fault max) | marked as |')
    print('|---|---|---|---|---|---|')
    for result in results:
        readable = ('complete' if not result['repaired'] else 'repaired') + (
            f', {result["steps"] / result["simulated_before_kill"]:.1%} of the steps '
            'published before the kill' if result['simulated_before_kill'] else '')
        marked = (f'{result["runs"]} simulator run(s), {result["segments"]} segment(s), '
                  f'{result["bridged"]} bridged step(s)')
        if result['fault'] == KS3_TOGGLED:
            low, high = result['stiffness_range_n_per_m']
            marked += (f'; Ks3 recorded {low:.3g}-{high:.3g} N/m, '
                       f'{len(result["refused"])} of {TOGGLES} changes refused')
        if result['fault'] == SECOND_GENERATOR:
            marked += f'; other_generators {result["other_generators"]} (ERROR)'
        label = f'kill -9 of {result["fault"]}' if result['fault'] in KILLED else result['fault']
        peak = result['peak_after_m_per_s2']
        after = 'not recorded' if np.isnan(peak) else f'{peak:.3g} m/s² ({peak / reference:.2f})'
        print(f'| {label} | {result["steps"]} | {result["lost"]} | {readable} | '
              f'{after} | {marked} |')
    if arguments.start_runs:
        start_orders(work, arguments.start_runs, arguments.start_stream_s)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
