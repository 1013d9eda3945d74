"""Faults a user meets, over real DDS: nodes started in any order, a recorder killed with -9.

Each test runs the graph's node processes in their own domain (GraphRunner); the bag is what
is checked, read with rosbags after the nodes stopped.
"""
from __future__ import annotations

import itertools
import os
import resource
import signal
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from railvib_ros.protocol import graph
from railvib_ros.protocol.step_record import STEP_FIELDS
from railvib_ros.analysis.bag import read_step_records
from railvib_ros.cli import analyze, bag_repair
from railvib_ros.harness.graph_runner import CLIENT_NODE, GraphRunner, wait_until
from railvib_ros.nodes.parameters import node_defaults

SIM, TRACK, RECORDER = graph.SIMULATOR_NODE, graph.TRACK_NODE, graph.RECORDER_NODE
START_RUNS = 10  # per start order
STREAM_S, RATE_HZ = 0.3, 1000  # the default preset's rate
CHUNK = node_defaults(TRACK)['chunk_samples']  # config/nodes.yaml
STEPS = int(STREAM_S * RATE_HZ)  # every sample a step: the stream's end is flushed


def _first_stream_sample(bag: Path) -> list[int]:
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == graph.IRREGULARITY_TOPIC]
        return [int(reader.deserialize(data, c.msgtype).data[0])
                for c, _, data in reader.messages(connections=connections)]


ORDERS = list(itertools.permutations((RECORDER, SIM, TRACK)))
# run 0 of each order in the suite; the other START_RUNS - 1 under -m stress (and
# benchmarks/bench_faults.py --start-runs)
RUNS = [0] + [pytest.param(run, marks=pytest.mark.stress) for run in range(1, START_RUNS)]


@pytest.mark.graph
@pytest.mark.parametrize('run', RUNS, ids=lambda run: f'run{run}')
@pytest.mark.parametrize('order', ORDERS, ids='-'.join)
def test_started_at_once_in_any_order_the_bag_starts_at_step_1_and_sample_0(
        tmp_path, order, run, recorded_counts):
    # the handshake (railvib_ros.protocol.readiness): the generator streams once the simulator and
    # the recorder are matched with it and with each other, whoever starts first
    full_run = graph.full_run_parameters()
    bag = tmp_path / 'bag'
    parameters = {RECORDER: {'bag_path': str(bag)}, SIM: full_run[SIM],
                  TRACK: {'duration_s': STREAM_S, **full_run[TRACK]}}
    with GraphRunner(log_dir=tmp_path / 'logs') as runner:
        for name in order:  # no wait between the starts
            runner.start(name, parameters=parameters[name])
        wait_until(lambda: recorded_counts(bag).get(graph.STEP_TOPIC, 0) >= STEPS
                   and recorded_counts(bag).get(graph.IRREGULARITY_TOPIC, 0) >= STEPS // CHUNK,
                   timeout_s=60.0)
        assert runner.stop() == {RECORDER: 0, SIM: 0, TRACK: 0}
    records = read_step_records(bag)
    np.testing.assert_array_equal(records.step_index, np.arange(1, STEPS + 1))
    assert _first_stream_sample(bag) == list(range(0, int(STREAM_S * RATE_HZ), CHUNK))


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_recorder_killed_bag_repaired_holds_what_was_simulated(tmp_path, graph_runner, probe,
                                                               storage, capsys):
    bag = tmp_path / 'bag'
    recorder = graph_runner.start(RECORDER, parameters={'bag_path': str(bag),
                                                        'storage': storage})
    graph_runner.start(SIM)
    graph_runner.start(TRACK, parameters={'wait_for_nodes': [SIM, RECORDER, CLIENT_NODE]})
    probe.wait_until(lambda: len(probe.steps) >= 4000, timeout_s=60.0)
    os.kill(recorder.process.pid, signal.SIGKILL)
    simulated = int(probe.steps[-1][0])  # the step index the simulator had published
    recorder.returncode = recorder.process.wait()
    assert graph_runner.stop() == {RECORDER: -signal.SIGKILL, SIM: 0, TRACK: 0}
    assert bag_repair.main([str(bag)]) == 0
    assert 'repaired' in capsys.readouterr().out
    records = read_step_records(bag)
    steps = records.step_index
    np.testing.assert_array_equal(steps, np.arange(1, steps.size + 1))  # from 1, no hole
    assert steps.size >= 0.99 * simulated, (steps.size, simulated)
    if storage == 'mcap':  # mcap's own reader reads it whole, through the rebuilt summary
        mcap_reader = pytest.importorskip('mcap.reader', reason='mcap not installed (optional)')
        with next(bag.glob('*.mcap')).open('rb') as stream:
            reader = mcap_reader.make_reader(stream)
            counts = reader.get_summary().statistics.channel_message_counts
            # the steps, the stream's chunks and the latched step layout
            assert sum(counts.values()) == steps.size + len(_first_stream_sample(bag)) + 1
    assert analyze.main([str(bag), '--repair', '--output-dir', str(tmp_path / 'out'),
                         '--no-figures']) == 0
    assert 'complete, left as it is' in capsys.readouterr().out


def test_a_full_disk_ends_the_recorder_in_one_line_and_its_bag_repairs_elsewhere(
        tmp_path, graph_runner, capsys):
    # the recorder may write files of at most 1 MB (RLIMIT_FSIZE, inherited; SIGXFSZ ignored
    # so that a write fails as on a full disk instead of killing the process): its bag stops
    # growing a few seconds in
    bag = tmp_path / 'bag'
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (1_000_000, limit[1]))
    try:
        recorder = graph_runner.start(RECORDER, parameters={'bag_path': str(bag)})
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limit)
        signal.signal(signal.SIGXFSZ, handler)
    simulator = graph_runner.start(SIM)  # the recorder its only subscriber
    graph_runner.start(TRACK, parameters={'wait_for_nodes': [SIM, RECORDER]})
    wait_until(lambda: recorder.process.poll() is not None, timeout_s=90.0)
    recorder.returncode = recorder.process.returncode
    assert recorder.returncode == 1, recorder.stderr()[-2000:]  # cannot work: exit 1
    lines = [line for line in recorder.stderr().splitlines() if 'FATAL' in line]
    assert len(lines) == 1 and 'cannot write the bag' in lines[0], recorder.stderr()[-2000:]
    assert 'Traceback' not in recorder.stderr(), recorder.stderr()[-3000:]
    # the simulator notices that its records go nowhere any more, and steps on
    wait_until(lambda: 'lost their last subscriber' in simulator.stderr(), timeout_s=30.0)
    assert graph_runner.stop() == {RECORDER: 1, SIM: 0, TRACK: 0}
    repaired = tmp_path / 'repaired'
    assert bag_repair.main([str(bag), '--output', str(repaired)]) == 0, capsys.readouterr()
    records = read_step_records(repaired)
    steps = records.step_index
    assert steps.size > 1000
    np.testing.assert_array_equal(steps, np.arange(1, steps.size + 1))  # from 1, no hole


def test_simulator_killed_and_restarted_joins_the_stream_without_a_transient(
        tmp_path, graph_runner, probe, offline, capsys):
    # a new simulator joins the running stream mid-way: a new run (run id), its rail faded in
    # from its first heights; nothing beyond the unfaulted run's peak (the offline core on the
    # same stream)
    # the new process needs 2-5 s to start and be discovered (more on a loaded host): the
    # stream outlasts that by far; the test ends once the new run has 2 s of steps
    bag, seconds = tmp_path / 'bag', 30.0
    consumers = {'wait_for_nodes': [RECORDER, CLIENT_NODE]}
    graph_runner.start(RECORDER, parameters={'bag_path': str(bag)})
    simulator = graph_runner.start(SIM, parameters=consumers)
    graph_runner.start(TRACK, parameters={'duration_s': seconds, 'wait_for_nodes': [
        SIM, RECORDER, CLIENT_NODE]})
    probe.wait_until(lambda: len(probe.steps) >= 2000, timeout_s=60.0)
    os.kill(simulator.process.pid, signal.SIGKILL)
    simulator.process.wait()
    graph_runner.nodes.pop(SIM)
    graph_runner.start(SIM, parameters=consumers)  # steps once the recorder and probe match
    run_field = STEP_FIELDS.index('run_id')
    first_run = probe.steps[0][run_field]

    def second_run_steps() -> int:
        return sum(1 for step in list(probe.steps) if step[run_field] != first_run)

    probe.wait_until(lambda: second_run_steps() >= 2000, timeout_s=60.0,
                     describe=lambda: f'{len(probe.steps)} steps, {second_run_steps()} of '
                     'the second run')
    codes = graph_runner.stop()
    assert codes == {RECORDER: 0, TRACK: 0, SIM: 0}, codes
    records = read_step_records(bag)
    runs = list(dict.fromkeys(records.run_id))
    assert len(runs) == 2
    for run in runs:  # each run whole and in order, from step 1
        steps = records.step_index[records.run_id == run]
        np.testing.assert_array_equal(steps, np.arange(1, steps.size + 1))
    second = records.run_id == runs[1]
    assert records.bridged[second][:400].all()  # the joined stream faded in
    clean = offline(sample_count=int(seconds * RATE_HZ))
    peak = np.abs(records.hub_acceleration_m_per_s2).max()
    assert peak <= 1.1 * np.abs(clean.hub_acceleration_m_per_s2).max()
    capsys.readouterr()
    assert analyze.main([str(bag), '--output-dir', str(tmp_path / 'out'), '--no-figures']) == 0
    # the track streamed while no simulator ran is said (the restart's seconds)
    report = capsys.readouterr().out
    assert 'were never simulated (2 simulator run(s)' in report, report
