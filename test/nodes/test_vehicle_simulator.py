"""Graph tests: the node executables as separate processes over real DDS (own domain)."""
from __future__ import annotations

import contextlib
import math
import signal
import time

import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import get_parameter_value
from rclpy.qos import ReliabilityPolicy
from rosbags.highlevel import AnyReader
from geometry_msgs.msg import AccelStamped
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from railvib_ros.protocol import graph
from railvib_ros.protocol.flow import OUTPUT_WINDOW_STEPS, recorder_report
from railvib_ros.analysis.bag import read_step_records, read_step_rows
from railvib_ros.harness.graph_runner import CLIENT_NODE, wait_for_node, wait_for_subscribers
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel
from railvib_ros.nodes.common import STREAM_QOS
from railvib_ros.nodes.parameters import node_defaults
from railvib_ros.protocol.step_record import decode_records, STEP_FIELDS
from railvib_ros.protocol.stream import chunk_layout, encode_chunk

SIM = graph.SIMULATOR_NODE
TRACK = graph.TRACK_NODE
STIFFNESS = 'elastic_layer_stiffness_n_per_m'
# the last stream samples are the rail reconstruction's look-ahead: no step ends there
LOOKAHEAD = kernel(load_vehicle_config().simulation.rail_reconstruction).lookahead


def _no_tracebacks(runner) -> None:
    for node in runner.nodes.values():
        assert 'Traceback' not in node.stderr(), node.stderr()


@pytest.mark.parametrize('scheme, support', [('', ''), ('hertz', ''), ('', 'zhai_2004')])
def test_lockstep_outputs_equal_the_offline_core(graph_runner, probe, offline, scheme, support):
    # lock-step: one step per input sample, deterministic; same seed and preset as offline,
    # with linear and with nonlinear Hertz contact, on a rigid track and on a track support
    graph_runner.start(SIM, parameters={'pacing': 'lockstep', 'scheme': scheme,
                                        'track_support': support})
    probe.wait_connected()
    graph_runner.start(TRACK, parameters={'duration_s': 2.0, 'rate_scale': 2.0, 'seed': 11})
    probe.wait_until(lambda: len(probe.steps) >= 2000, timeout_s=30.0)
    probe.wait(0.3)
    records = decode_records(probe.records())
    # the stream's end is flushed: N samples, N steps
    assert len(records.step_index) == 2000
    np.testing.assert_array_equal(records.step_index, np.arange(1, 2001))
    reference = offline(sample_count=2000, seed=11, scheme=scheme, track_support=support)
    np.testing.assert_allclose(records.hub_acceleration_m_per_s2,
                               reference.hub_acceleration_m_per_s2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(records.contact_force_n, reference.contact_force_n,
                               rtol=1e-12)
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}
    _no_tracebacks(graph_runner)


def test_lockstep_as_fast_as_it_goes_never_drops_and_equals_the_offline_core(
        graph_runner, probe, offline, tmp_path, recorded_counts):
    # rate_scale 0: the generator is paced only by the simulator's progress reports, the
    # simulator by the recorder's (railvib_ros.protocol.flow); 10 s of track
    bag = tmp_path / 'bag'
    samples = 10_000
    graph_runner.start_run(graph.full_run(bag_path=str(bag)), overrides={
        SIM: {'pacing': 'lockstep', 'publish_per_wheel': False},
        TRACK: {'duration_s': samples / 1000, 'rate_scale': 0.0, 'seed': 5}})
    steps = samples
    probe.wait_until(lambda: recorded_counts(bag).get(graph.STEP_TOPIC, 0) >= steps,
                     timeout_s=120.0)
    probe.wait_until(lambda: probe.statuses and probe.statuses[-1]['steps'] >= steps,
                     timeout_s=10.0)
    status = probe.statuses[-1]
    chunks = samples // node_defaults(TRACK)['unpaced_chunk_samples']
    assert status['dropped_samples'] == 0 and status['chunks']['accepted'] == chunks
    assert sum(status['chunks'].values()) == chunks  # nothing but accepted chunks
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0, SIM: 0, TRACK: 0}
    records = read_step_records(bag)
    np.testing.assert_array_equal(records.step_index, np.arange(1, steps + 1))
    # the same discrete system: the node steps it in batches, the offline core as a whole run
    # (filter banks), so they differ only by rounding (1.6e-9 m/s² of 8 m/s² seen)
    expected = offline(sample_count=samples, seed=5).hub_acceleration_m_per_s2
    np.testing.assert_allclose(records.hub_acceleration_m_per_s2, expected, rtol=0,
                               atol=1e-9 * np.abs(expected).max())


def test_lockstep_with_every_output_recorded_loses_no_per_wheel_message(
        graph_runner, probe, tmp_path, recorded_counts):
    # the recorder is the slowest node here: the simulator waits for its progress on the 16
    # per-wheel topics too (their stamps), so that none of their messages is lost; the
    # messages are the step records' values (published as bytes serialized once)
    bag = tmp_path / 'bag'
    samples = 4000
    graph_runner.start_run(graph.full_run(bag_path=str(bag)), overrides={
        graph.RECORDER_NODE: {'record_typed_topics': True},
        SIM: {'pacing': 'lockstep', 'stamp_source': 'simulation'},
        TRACK: {'duration_s': samples / 1000, 'rate_scale': 0.0}})
    steps = samples
    probe.wait_until(lambda: min(recorded_counts(bag).get(topic, 0) for topic in
                                 (graph.STEP_TOPIC, *graph.TYPED_TOPICS)) >= steps,
                     timeout_s=180.0)
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0, SIM: 0, TRACK: 0}
    _no_tracebacks(graph_runner)
    records = read_step_records(bag)
    np.testing.assert_array_equal(records.step_index, np.arange(1, steps + 1))
    values: dict[str, list[float]] = {topic: [] for topic in graph.TYPED_TOPICS}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages(
                connections=[c for c in reader.connections if c.topic in values]):
            message = reader.deserialize(raw, connection.msgtype)
            stamp_ns = message.header.stamp.sec * 10 ** 9 + message.header.stamp.nanosec
            # stamp_source simulation: step k is stamped k ms
            assert stamp_ns == (len(values[connection.topic]) + 1) * 1_000_000
            values[connection.topic].append(
                message.accel.linear.z if connection.msgtype == graph.ACCEL_STAMPED
                else message.wrench.force.z)
    for wheel_index, wheel in enumerate(graph.WHEELS):
        np.testing.assert_array_equal(values[graph.hub_acceleration_topic(wheel)],
                                      records.hub_acceleration_m_per_s2[:, wheel_index])
        np.testing.assert_array_equal(values[graph.contact_force_topic(wheel)],
                                      records.contact_force_n[:, wheel_index])


def test_lockstep_waits_for_a_recorder_behind_on_a_per_wheel_topic(graph_runner, probe):
    # a consumer that reports (railvib_ros.protocol.flow) having received step 1 of a per-wheel
    # topic and no further holds the run OUTPUT_WINDOW_STEPS after it; when it moves on, so does
    # the run
    topic = graph.hub_acceleration_topic(graph.WHEELS[0])
    probe.node.create_subscription(AccelStamped, topic, lambda message: None, STREAM_QOS)
    reports = probe.node.create_publisher(String, graph.PROGRESS_TOPIC, 10)
    received_ns = [1_000_000]   # stamp_source simulation: step k is stamped k ms

    def report() -> None:
        reports.publish(String(data=recorder_report('/slow_recorder', {},
                                                    {topic: received_ns[0]})))

    probe.node.create_timer(0.1, report)
    graph_runner.start(SIM, parameters={'pacing': 'lockstep', 'stamp_source': 'simulation'})
    probe.wait_connected()
    graph_runner.start(TRACK, parameters={'duration_s': 5.0, 'rate_scale': 0.0})
    probe.wait_until(lambda: len(probe.steps) >= OUTPUT_WINDOW_STEPS, timeout_s=60.0)
    probe.wait(2.0)
    held = probe.statuses[-1]['steps']
    # a lock-step batch is stepped whole once it starts
    batch = node_defaults(graph.SIMULATOR_NODE)['lockstep_batch_steps']
    assert OUTPUT_WINDOW_STEPS <= held <= 1 + OUTPUT_WINDOW_STEPS + batch, held
    received_ns[0] = 5_000_000_000
    probe.wait_until(lambda: len(probe.steps) >= 5000, timeout_s=60.0)
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}
    _no_tracebacks(graph_runner)


def test_the_batched_topic_carries_the_same_records(graph_runner, probe, tmp_path,
                                                    recorded_counts):
    bag = tmp_path / 'bag'
    topics = [graph.STEP_TOPIC, graph.STEP_BATCH_TOPIC]
    graph_runner.start_run(graph.full_run(bag_path=str(bag)), overrides={
        graph.RECORDER_NODE: {'topics': [graph.relative(t) for t in topics]},
        SIM: {'pacing': 'lockstep', 'batch_steps': 64},
        TRACK: {'duration_s': 2.0, 'rate_scale': 0.0}})
    steps = 2000
    probe.wait_until(lambda: recorded_counts(bag).get(graph.STEP_TOPIC, 0) >= steps,
                     timeout_s=60.0)
    probe.wait(1.0)  # the last, partial batch goes out when the simulator waits for input
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0, SIM: 0, TRACK: 0}
    # batches of 64 (and a partial one whenever the simulator caught up with its input)
    assert recorded_counts(bag)[graph.STEP_BATCH_TOPIC] >= -(-steps // 64)
    per_step, batched = (read_step_rows(bag, topic=topic) for topic in topics)
    assert per_step.shape == (steps, len(STEP_FIELDS))
    np.testing.assert_array_equal(batched, per_step)


def test_lockstep_with_input_at_the_substep_rate(graph_runner, probe, offline):
    # the paper's condition 1 is sampled at 10 kHz: 10 sub-steps of 0.1 ms per 1 ms step, one
    # stream sample each; equal to the offline core fed the same way
    graph_runner.start(SIM, parameters={'pacing': 'lockstep', 'substeps': 10,
                                        'input_samples_per_step': 10})
    probe.wait_connected()
    graph_runner.start(TRACK, parameters={'track_preset': 'paper_condition_1',
                                          'chunk_samples': 100, 'duration_s': 0.5})
    probe.wait_until(lambda: len(probe.steps) >= 500, timeout_s=30.0)
    probe.wait(0.3)
    records = decode_records(probe.records())
    # 10 samples per step, the stream's end flushed: every step
    np.testing.assert_array_equal(records.step_index, np.arange(1, 501))
    reference = offline(sample_count=5000, track_preset='paper_condition_1', substeps=10,
                        chunk_samples=100)
    scale = np.abs(reference.hub_acceleration_m_per_s2).max()
    np.testing.assert_allclose(records.hub_acceleration_m_per_s2,
                               reference.hub_acceleration_m_per_s2, rtol=0, atol=1e-9 * scale)
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}
    _no_tracebacks(graph_runner)


def test_impacts_in_real_time_at_the_substep_rate_are_the_core_s_and_not_under_sampled(
        graph_runner, probe, offline):
    # the run of `impacts:=true` (Hertz contact, 10 sub-steps a step each fed a sample) over
    # fra_class_6_joint's 4 mrad dipped joint at 90 m (every axle over it by 5 s), in real
    # time: every step, the offline core's forces on the same stream, nothing flagged; the
    # joint's impact is there (P1 ~1.9 P0 on the preset's roughness)
    impacts = graph.full_run_parameters(impacts=True)
    graph_runner.start(SIM, parameters={'pacing': 'realtime', **impacts[SIM],
                                        'wait_for_nodes': []})
    probe.wait_connected()
    duration_s, per_step = 5.5, impacts[SIM]['input_samples_per_step']
    graph_runner.start(TRACK, parameters={**impacts[TRACK], 'wait_for_nodes': [SIM],
                                          'track_preset': 'fra_class_6_joint',
                                          'duration_s': duration_s})
    steps = int(round(duration_s * 1000))
    probe.wait_until(lambda: len(probe.steps) >= steps, timeout_s=60.0,
                     describe=lambda: f'{len(probe.steps)} steps: {probe.statuses[-1:]}')
    probe.wait(0.3)
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}
    _no_tracebacks(graph_runner)
    records = decode_records(probe.records())
    np.testing.assert_array_equal(records.step_index, np.arange(1, steps + 1))
    assert not records.under_sampled.any()
    reference = offline(sample_count=steps * per_step, track_preset='fra_class_6_joint',
                        substeps=per_step, chunk_samples=impacts[TRACK]['chunk_samples'],
                        scheme='hertz')
    scale = np.abs(reference.contact_force_n).max()
    np.testing.assert_allclose(records.contact_force_n, reference.contact_force_n, rtol=0,
                               atol=1e-9 * scale)
    joint = slice(4000, 5100)
    assert records.contact_force_n[joint].max() > 1.5 * records.contact_force_n[:3000].mean()


def test_typed_topics_are_published_while_subscribed_with_every_step_from_then(
        graph_runner, probe):
    from geometry_msgs.msg import AccelStamped

    # real time, 3 s: no typed subscriber for the first second, then one joins
    graph_runner.start(SIM, parameters={'pacing': 'realtime', 'publish_per_wheel': True,
                                        'stamp_source': 'simulation'})
    probe.wait_connected()
    graph_runner.start(TRACK, parameters={'duration_s': 3.0})
    probe.wait_until(lambda: len(probe.steps) >= 1000, timeout_s=30.0)
    probe.wait_until(lambda: len(probe.statuses) >= 2, timeout_s=10.0)
    assert probe.statuses[-1]['typed_messages'] == 0  # nobody listened: nothing published
    wheel = graph.WHEELS[2]
    received: list[tuple[int, float]] = []
    probe.node.create_subscription(
        AccelStamped, graph.hub_acceleration_topic(wheel),
        lambda m: received.append((m.header.stamp.sec * 1000 + m.header.stamp.nanosec
                                   // 1_000_000, m.accel.linear.z)), STREAM_QOS)
    probe.wait_until(lambda: len(probe.steps) >= 3000, timeout_s=30.0)
    probe.wait(0.5)
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}
    steps, values = np.array(received).T
    # it joined mid-run and got every step from its first on, each with the record's value
    assert 1000 < steps[0] < 2900, steps[0]
    np.testing.assert_array_equal(steps, np.arange(steps[0], 3001))
    records = decode_records(probe.records())
    np.testing.assert_array_equal(
        values, records.hub_acceleration_m_per_s2[steps.astype(int) - 1, 2])
    status = probe.statuses[-1]
    # only the subscribed topic's messages went out
    assert 0 < status['typed_messages'] <= 3000 - steps[0] + 1, status


def test_live_stiffness_change_and_refusals(graph_runner, probe, offline):
    graph_runner.start(SIM, parameters={'pacing': 'lockstep'})
    probe.wait_connected()
    # slow stream (0.5× real time) so the change lands mid-run
    graph_runner.start(TRACK, parameters={'duration_s': 3.0, 'rate_scale': 0.5})
    probe.wait_until(lambda: len(probe.steps) >= 300, timeout_s=30.0)
    refusals = {
        'NaN': (STIFFNESS, math.nan),
        'zero': (STIFFNESS, 0.0),
        'negative': (STIFFNESS, -5.0e7),
        'too large': (STIFFNESS, 1.0e12),
        'below the physical preset\'s range (1e7 N/m: config/vehicle.yaml)': (STIFFNESS, 1.0e2),
        'wrong type': (STIFFNESS, 'stiff'),
        'not a number, as ros2 param set sends it': (STIFFNESS, get_parameter_value('stiff')),
        'a number too large, as ros2 param set sends it': (STIFFNESS,
                                                           get_parameter_value('2.0e12')),
        'read-only': ('pacing', 'realtime'),
        'negative damping': ('elastic_layer_damping_n_s_per_m', -1.0),
        'negative ramp': ('stiffness_ramp_s', -1.0),
    }
    for label, (name, value) in refusals.items():
        result = probe.set_parameter(SIM, name, value)
        assert not result.successful, label
        assert result.reason, label
        if 'not a number' in label or 'wrong type' in label:  # the node's reason, not rclpy's
            assert f"{STIFFNESS} must be a number, got 'stiff'" == result.reason, label
        probe.wait(0.05)
    before = len(probe.steps)
    probe.wait(0.5)
    assert len(probe.steps) > before  # the stream went on through the refusals
    # the exact request of `ros2 param set /vehicle_simulator ... 2.0e8`: YAML 1.1 reads the
    # text as a string, and the simulator takes it as the number
    request = get_parameter_value('2.0e8')
    assert request.type == ParameterType.PARAMETER_STRING
    result = probe.set_parameter(SIM, STIFFNESS, request)
    assert result.successful, result.reason
    probe.wait_until(lambda: len(probe.steps) >= 3000, timeout_s=30.0)
    records = decode_records(probe.records())
    # the change ramps over stiffness_ramp_s (nodes.yaml) in stages, from 1e8 to 2e8
    changed = np.flatnonzero(records.stiffness_n_per_m != 1.0e8)
    ramp_s = node_defaults(SIM)['stiffness_ramp_s']
    assert changed.size and ramp_s > 0
    ramp = records.stiffness_n_per_m[changed[0]:]
    assert np.all(np.diff(ramp) >= 0) and ramp[0] < 2.0e8 and ramp[-1] == 2.0e8
    assert np.count_nonzero(ramp < 2.0e8) == pytest.approx(ramp_s / 1e-3, abs=10)
    # each stage acts from its first step: equal to the offline run changed there
    reference = offline(sample_count=3000, stiffness_change=(int(changed[0]), 2.0e8),
                        ramp_s=ramp_s)
    unchanged = offline(sample_count=3000)
    np.testing.assert_allclose(records.hub_acceleration_m_per_s2,
                               reference.hub_acceleration_m_per_s2, atol=1e-9)
    # and it differs from the unchanged run by far more than that tolerance (on this long-wave
    # track the hubs follow the rail: Ks3 moves their accelerations by ~0.3 %, no more)
    difference = np.abs(records.hub_acceleration_m_per_s2[changed[0]:]
                        - unchanged.hub_acceleration_m_per_s2[changed[0]:]).max()
    assert difference > 1e-3 * np.abs(unchanged.hub_acceleration_m_per_s2).max()
    # `ros2 param set ... 300000000` sends an integer: taken as 3e8 N/m
    result = probe.set_parameter(SIM, STIFFNESS, get_parameter_value('300000000'))
    assert result.successful, result.reason
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}
    _no_tracebacks(graph_runner)


def _chunk_message(first: int, count: int = 10, *, value: float = 1e-5) -> Float64MultiArray:
    positions = 0.0222 * (first + np.arange(count))
    heights = value * np.sin(positions)
    message = Float64MultiArray()
    message.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride)
                          for label, size, stride in chunk_layout(count)]
    message.data = encode_chunk(first, positions, heights, -heights).tolist()
    return message


def test_a_segment_begins_with_an_output_step(graph_runner, probe):
    # 10 samples per output step: a restart after 15 samples leaves 5 that fill no step;
    # they are dropped and the new segment's first step begins at its first sample
    graph_runner.start(SIM, parameters={'pacing': 'lockstep', 'substeps': 10,
                                        'input_samples_per_step': 10})
    probe.wait_connected()
    publisher = probe.node.create_publisher(Float64MultiArray, graph.IRREGULARITY_TOPIC,
                                            STREAM_QOS)
    wait_for_subscribers(publisher, 1, timeout_s=20.0)
    for message in (_chunk_message(0, 15), _chunk_message(0, 20)):   # index 0: a restart
        publisher.publish(message)
        time.sleep(0.05)
    # segment 0: one step (flushed at the restart); segment 1: two pushes, one step out
    probe.wait_until(lambda: len(probe.steps) >= 2, timeout_s=20.0)
    probe.wait_until(lambda: probe.statuses and probe.statuses[-1]['segments'] == 2,
                     timeout_s=10.0)
    probe.wait(0.5)
    records = decode_records(probe.records())
    assert records.segment.tolist() == [0, 1] and records.step_index.tolist() == [1, 2]
    assert probe.statuses[-1]['dropped_samples'] == 5
    assert np.all(np.isfinite(records.hub_acceleration_m_per_s2))
    assert graph_runner.stop() == {SIM: 0}
    _no_tracebacks(graph_runner)


def test_bad_stream_messages_are_dropped_and_counted(graph_runner, probe):
    graph_runner.start(SIM, parameters={'pacing': 'lockstep'})
    probe.wait_connected()
    publisher = probe.node.create_publisher(Float64MultiArray, graph.IRREGULARITY_TOPIC,
                                            STREAM_QOS)
    wait_for_subscribers(publisher, 1, timeout_s=20.0)
    wrong_layout = _chunk_message(10)
    wrong_layout.layout.dim[1].label = 'x,y,z,w'
    short = _chunk_message(10)
    short.data = list(short.data)[:-3]
    nan = _chunk_message(10)
    nan.data = [math.nan if i == 6 else v for i, v in enumerate(nan.data)]
    infinite = _chunk_message(10)
    infinite.data = [math.inf if i == 7 else v for i, v in enumerate(infinite.data)]
    sequence = [_chunk_message(0), wrong_layout, short, nan, infinite, _chunk_message(10),
                _chunk_message(0 + 5), _chunk_message(10),  # stale: reordered, duplicate
                _chunk_message(40),                          # gap of 20 samples
                _chunk_message(0), _chunk_message(10)]       # generator restart
    for message in sequence:
        publisher.publish(message)
        time.sleep(0.02)
    # segment 0: samples 0-49, 20-39 bridged (the 20-sample gap), all 50 stepped when the
    # restart (index 0, no stream id) ends it; segment 1: 20 samples, the last 7 look-ahead
    steps = 50 + 20 - LOOKAHEAD
    probe.wait_until(lambda: len(probe.steps) >= steps, timeout_s=20.0)
    probe.wait_until(lambda: probe.statuses and probe.statuses[-1]['steps'] >= steps,
                     timeout_s=10.0)
    status = probe.statuses[-1]
    assert status['chunks'] == {'accepted': 3, 'gap': 1, 'restart': 1, 'resync': 0,
                                'implausible': 0, 'stale': 2, 'rate_mismatch': 0,
                                'malformed': 2, 'non_finite': 2, 'implausible_rail': 0,
                                'overflow': 0}
    assert status['missing_samples'] == status['bridged_samples'] == 20
    assert status['segments'] == 2
    records = decode_records(probe.records())
    assert len(records.step_index) == steps
    assert np.all(np.isfinite(probe.records()))
    np.testing.assert_array_equal(records.step_index, np.arange(1, steps + 1))
    np.testing.assert_array_equal(records.segment, [0] * 50 + [1] * (20 - LOOKAHEAD))
    # step k ends at sample k - 1: the bridged samples, then segment 0's continued end
    bridged = set(range(21, 41)) | set(range(51 - LOOKAHEAD, 51))
    assert set((np.flatnonzero(records.bridged) + 1).tolist()) == bridged
    assert graph_runner.stop() == {SIM: 0}
    _no_tracebacks(graph_runner)


def test_generator_killed_and_restarted_begins_a_new_segment(graph_runner, probe, offline):
    # kill -9 of the generator half-way, then a new one: the new stream (another identity,
    # from its own start) is a new segment on which the vehicle starts again at rest; no
    # rail step reaches the model, so no hub acceleration exceeds the unfaulted run's
    graph_runner.start(SIM, parameters={'pacing': 'lockstep'})
    probe.wait_connected()
    track = graph_runner.start(TRACK, parameters={'duration_s': 3.0, 'rate_scale': 1.0})
    probe.wait_until(lambda: len(probe.steps) >= 1500, timeout_s=30.0)
    track.process.kill()
    assert track.process.wait(timeout=10) == -signal.SIGKILL
    code, _ = graph_runner.restart(TRACK, parameters={'duration_s': 1.0, 'rate_scale': 2.0})
    assert code == -signal.SIGKILL
    # the new stream's 1 000 samples, all stepped (its end is flushed)
    probe.wait_until(lambda: probe.statuses and probe.statuses[-1]['segments'] == 2
                     and probe.statuses[-1]['queued_samples'] == 0
                     and probe.statuses[-1]['steps'] >= 1500 + 1000,
                     timeout_s=30.0)
    probe.wait(1.0)
    records = decode_records(probe.records())
    first = int(np.flatnonzero(records.segment == 1)[0])
    np.testing.assert_array_equal(records.step_index, np.arange(1, len(records.step_index) + 1))
    assert set(records.segment.tolist()) == {0, 1}
    assert probe.statuses[-1]['chunks']['restart'] == 1
    unfaulted = offline(sample_count=3000)
    bound = 1.1 * np.abs(unfaulted.hub_acceleration_m_per_s2).max()
    assert np.abs(records.hub_acceleration_m_per_s2).max() <= bound
    # the first segment is the unfaulted run up to its continued end
    np.testing.assert_allclose(records.hub_acceleration_m_per_s2[:first - LOOKAHEAD],
                               unfaulted.hub_acceleration_m_per_s2[:first - LOOKAHEAD],
                               rtol=0, atol=1e-9)
    assert records.bridged[first - LOOKAHEAD:first].all()
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}
    _no_tracebacks(graph_runner)


def test_starvation(graph_runner, probe):
    # real time without input: no step before the stream begins, and none after it ends —
    # model time waits for the track instead of stepping on invented rail; when input comes
    # back (here a restarted generator) the wait is counted and the next step flagged
    graph_runner.start(SIM, parameters={'pacing': 'realtime'})
    probe.wait_until(lambda: len(probe.statuses) >= 2, timeout_s=20.0)
    assert probe.statuses[-1]['steps'] == 0 and not probe.steps
    probe.wait_connected()
    graph_runner.start(TRACK, parameters={'duration_s': 0.5})
    probe.wait_until(lambda: len(probe.steps) >= 500, timeout_s=30.0)
    probe.wait_until(lambda: probe.statuses[-1]['waiting_for_input'], timeout_s=10.0)
    probe.wait(1.0)
    assert len(probe.steps) == 500  # none after the stream's end
    # a loaded host may starve a stream now and then (its chunks late): each wait is counted
    # and its next step flagged, what the node promises; none is needed on a quiet one
    during_first = probe.statuses[-1]['starvations']
    code, _ = graph_runner.restart(TRACK, parameters={'duration_s': 0.5})  # a new generator
    assert code == 0
    probe.wait_until(lambda: len(probe.steps) >= 1000, timeout_s=30.0)
    probe.wait_until(lambda: probe.statuses[-1]['starvations'] > during_first, timeout_s=10.0)
    probe.wait(1.5)  # the status after the last step
    status = probe.statuses[-1]
    assert status['starved_s'] > 1.0 and status['chunks']['restart'] == 1
    records = decode_records(probe.records())
    np.testing.assert_array_equal(records.step_index, np.arange(1, 1001))
    # the step ending at the first sample after the wait is flagged, and one step per wait
    assert records.starved[500] and records.starved[:500].sum() == during_first
    assert records.starved.sum() == status['starvations']
    assert np.all(np.isfinite(records.hub_acceleration_m_per_s2))
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}
    _no_tracebacks(graph_runner)


def test_realtime_outputs_at_1khz_recorded_to_a_bag(graph_runner, probe, tmp_path,
                                                    recorded_counts):
    bag = tmp_path / 'bag'
    started_ns = time.time_ns()
    recorder = graph_runner.start(graph.RECORDER_NODE, parameters={
        'bag_path': str(bag), 'record_typed_topics': True})
    graph_runner.start(SIM, parameters={'pacing': 'realtime'})
    probe.node.create_subscription(Float64MultiArray, graph.IRREGULARITY_TOPIC,
                                   lambda message: None, STREAM_QOS)
    # the recorder must be connected to every output before the first step: the handshake
    graph_runner.start(TRACK, parameters={'duration_s': 3.0, 'wait_for_nodes': [
        SIM, graph.RECORDER_NODE, CLIENT_NODE]})
    probe.wait_until(lambda: probe.statuses and probe.statuses[-1]['steps'] >= 3000
                     and probe.statuses[-1]['waiting_for_input'], timeout_s=60.0)
    # a publisher that exits drops what its readers have not acknowledged yet: on a loaded
    # host the recorder may lag by seconds, so the graph stops once the recorder has put the
    # whole stream on disk (its metadata, checkpoint_period_s), or after the minute that
    # fails the counts below (the probe itself may miss steps under load: it is not what is
    # measured here)
    with contextlib.suppress(TimeoutError):
        probe.wait_until(lambda: min(recorded_counts(bag).get(topic, 0)
                                     for topic in graph.TYPED_TOPICS) >= 2999
                         and recorded_counts(bag).get(graph.STEP_TOPIC, 0) >= 3000
                         and recorded_counts(bag).get(graph.IRREGULARITY_TOPIC, 0) >= 300,
                         timeout_s=60.0)
    codes = graph_runner.stop()
    assert codes == {graph.RECORDER_NODE: 0, SIM: 0, TRACK: 0}, recorder.stderr()
    _no_tracebacks(graph_runner)
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        stamps: dict[str, list[int]] = {topic: [] for topic in graph.TYPED_TOPICS}
        for connection, _, raw in reader.messages(
                connections=[c for c in reader.connections if c.topic in stamps]):
            if connection.topic in stamps:
                stamp = reader.deserialize(raw, connection.msgtype).header.stamp
                stamps[connection.topic].append(stamp.sec * 10 ** 9 + stamp.nanosec)
    steps = counts[graph.STEP_TOPIC]
    # 3 s of chunks of config/nodes.yaml's size
    assert counts[graph.IRREGULARITY_TOPIC] == 3000 // node_defaults(TRACK)['chunk_samples']
    assert steps == 3000  # the 3 s of stream, its end flushed; then the model waits for more
    for topic in graph.TYPED_TOPICS:
        # every step from the first; SIGINT may cut the last step's publications short
        assert 0 <= steps - counts[topic] <= 1, topic
        # stamp_source ros_clock (nodes.yaml): step 1 is stamped with the wall clock, the
        # same for every topic, then 1 ms apart (checked below)
        assert started_ns < stamps[topic][0] < time.time_ns(), topic
        assert stamps[topic][:steps - 1] == stamps[graph.TYPED_TOPICS[0]][:steps - 1], topic
    # the model kept pace with the wall clock: its steps run on absolute 1 ms deadlines and
    # a loop more than max_catch_up_s behind skips deadlines (when the recorder received
    # them says nothing about that: on a loaded host it lags by seconds and catches up).
    # Only a stall of the whole VM that long may do it (the host has frozen this one for a
    # full second: docs/benchmarks.md, "Timing on this machine"), and then by no more than
    # the stall's steps; no data is lost either way (the counts and stamps above)
    status = probe.statuses[-1]
    catch_up_s = node_defaults(SIM)['max_catch_up_s']
    if status['lateness_max_s'] < catch_up_s:
        assert status['skipped_deadlines'] == 0, status
    records = read_step_records(bag)
    np.testing.assert_array_equal(records.step_index, np.arange(1, steps + 1))
    assert np.all(np.isfinite(records.hub_acceleration_m_per_s2))
    # a wait for input mid-stream (a stall of the host longer than the generator's lead_s may
    # empty the queue) is counted, timed and flagged on the step after it
    starved = np.flatnonzero(records.starved) + 1  # step numbers
    assert starved.size == status['starvations'], (starved, status)
    assert (status['starved_s'] > 0) == (status['starvations'] > 0), status
    # the stamps are 1 ms apart but where the schedule restarted: after skipped deadlines
    # (more than max_catch_up_s behind the clock) or after a wait for input (at a flagged
    # step) they jump forward to the clock, and never run ahead of it
    stamp_steps_ns = np.diff(stamps[graph.TYPED_TOPICS[0]])
    jumps = np.flatnonzero(stamp_steps_ns != 1_000_000)
    jumps_ns = stamp_steps_ns[jumps]
    assert np.all(jumps_ns > 0), (jumps_ns, status)  # in order, never back
    short = jumps[jumps_ns <= catch_up_s * 1e9] + 2  # the step stamped after the jump
    assert set(short.tolist()) <= set(starved.tolist()), (short, starved, status)
    assert jumps_ns.size == 0 or status['skipped_deadlines'] or status['starvations'], status
    assert stamps[graph.TYPED_TOPICS[0]][-1] < time.time_ns()


def test_a_recorded_step_costs_under_400_bytes_and_the_bag_describes_it(
        graph_runner, probe, tmp_path, recorded_counts):
    import json

    from railvib_ros.protocol.step_record import LAYOUT_LABEL, STEP_FIELDS

    bag = tmp_path / 'bag'
    graph_runner.start(graph.RECORDER_NODE, parameters={'bag_path': str(bag), 'topics': [
        graph.relative(graph.STEP_TOPIC), graph.relative(graph.STEP_LAYOUT_TOPIC)]})
    # the recorder subscribes to the layout after the simulator has published it: latched
    graph_runner.start(SIM, parameters={'pacing': 'lockstep',
                                        'wait_for_nodes': [graph.RECORDER_NODE]})
    graph_runner.start(TRACK, parameters={'duration_s': 4.0, 'rate_scale': 4.0,
                                          'wait_for_nodes': [SIM, graph.RECORDER_NODE]})
    steps = 4000
    probe.wait_until(lambda: recorded_counts(bag).get(graph.STEP_TOPIC, 0) >= steps,
                     timeout_s=60.0)
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0, SIM: 0, TRACK: 0}
    size = sum(f.stat().st_size for f in bag.iterdir() if f.suffix == '.mcap')
    assert size / steps <= 400, size / steps  # 0.1: ~1 175 bytes per step
    with AnyReader([bag]) as reader:
        (layout,) = [c for c in reader.connections if c.topic == graph.STEP_LAYOUT_TOPIC]
        (message,) = [reader.deserialize(raw, c.msgtype) for c, _, raw
                      in reader.messages(connections=[layout])]
    assert json.loads(message.data) == {'layout': LAYOUT_LABEL, 'fields': list(STEP_FIELDS)}
    np.testing.assert_array_equal(read_step_records(bag).step_index, np.arange(1, steps + 1))


@pytest.mark.parametrize('override, message', [
    ({'pacing': 'fast'}, 'pacing must be one of realtime, lockstep'),
    ({'vehicle_preset': 'maglev'}, "unknown preset 'maglev'"),
    ({'track_support': 'slab'}, "unknown track support 'slab'"),
    ({'vehicle_config_file': '/nonexistent/vehicle.yaml'}, 'cannot read'),
    ({'input_samples_per_step': 3}, 'input_samples_per_step: must be 1 or equal to substeps'),
    ({'rail_reconstruction': 'cubic'}, 'rail_reconstruction must be one of'),
    ({'wheel_flats': ['axle9_left length_m=0.05']}, "wheel flat on 'axle9_left': wheels are"),
    ({'wheel_flats': ['axle1_left length_m=2.0']}, 'longer than half the wheel circumference'),
    ({'scheme': 'fast'}, "unknown scheme 'fast'"),
    ({'contact_model': 'hertz', 'integrator': 'newmark'}, 'use integrator exact'),
    ({'stiffness_ramp': 0.5}, 'unknown parameter(s) stiffness_ramp'),
])
def test_bad_configuration_stops_start_up_with_one_line(start_up, override, message):
    # the executable's entry point in the test process (the process: the test below)
    code, lines = start_up(SIM, override)
    assert code == 2 and len(lines) == 1 and message in lines[0], (code, lines)
    assert lines[0].startswith(f'{SIM}: error: '), lines


def test_bad_configuration_ends_the_process_with_one_line_and_exit_2(graph_runner):
    node = graph_runner.start(SIM, parameters={'pacing': 'fast'})
    assert node.process.wait(timeout=60) == 2
    lines = node.stderr().strip().splitlines()
    assert len(lines) == 1 and 'pacing must be one of realtime, lockstep' in lines[0], lines
    assert lines[0].startswith(f'{SIM}: error: ') and node.stdout() == '', lines


def test_a_second_publisher_of_step_records_is_reported(graph_runner, probe):
    # another simulator in the domain (here: the probe publishing on the step topic) is
    # counted in the status and warned about; the records carry run ids to tell them apart
    graph_runner.start(SIM, parameters={'pacing': 'lockstep'})
    probe.wait_until(lambda: probe.statuses, timeout_s=30.0)
    assert probe.statuses[-1]['other_simulators'] == 0
    rogue = probe.node.create_publisher(Float64MultiArray, graph.STEP_TOPIC, 10)
    probe.wait_until(lambda: probe.statuses[-1]['other_simulators'] == 1, timeout_s=10.0)
    probe.node.destroy_publisher(rogue)
    probe.wait_until(lambda: probe.statuses[-1]['other_simulators'] == 0, timeout_s=10.0)
    assert graph_runner.stop() == {SIM: 0}
    assert 'other publisher(s) of /railvib/vehicle/step' in graph_runner.nodes[SIM].stderr()


@pytest.mark.parametrize('node_name', [SIM, TRACK, graph.RECORDER_NODE])
@pytest.mark.parametrize('stop_signal', [signal.SIGTERM, signal.SIGINT])
def test_a_stop_signal_repeated_until_the_node_is_gone_exits_0_without_traceback(
        graph_runner, probe, node_name, stop_signal, tmp_path):
    # SIGTERM (what a process manager sends) ends a running node as cleanly as SIGINT, and so
    # do more of them while it stops: Ctrl-C to `ros2 launch` reaches each node twice (the
    # terminal's and launch's), an impatient user presses it again (once a second SIGINT just
    # after the spin gave a KeyboardInterrupt traceback and exit -2)
    parameters = {'bag_path': str(tmp_path / 'bag')} if node_name == graph.RECORDER_NODE \
        else {}
    node = graph_runner.start(node_name, parameters=parameters)
    wait_for_node(node_name, context=probe.node.context, timeout_s=30.0)
    deadline_s = time.monotonic() + 15.0
    while node.process.poll() is None and time.monotonic() < deadline_s:
        node.process.send_signal(stop_signal)
        time.sleep(0.002)
    assert node.process.wait(timeout=1.0) == 0, node.stderr()
    assert 'Traceback' not in node.stderr(), node.stderr()


def test_publishers_take_the_standard_qos_overrides(graph_runner, probe):
    # what a ROS 2 user sets for a topic: qos_overrides./<topic>.publisher.<policy>
    graph_runner.start(SIM, parameters={
        f'qos_overrides.{graph.STEP_TOPIC}.publisher.reliability': 'best_effort',
        f'qos_overrides.{graph.hub_acceleration_topic("axle1_left")}.publisher.depth': 20})
    graph_runner.start(TRACK, parameters={
        f'qos_overrides.{graph.IRREGULARITY_TOPIC}.publisher.reliability': 'best_effort'})
    node = probe.node

    def offered(topic):
        infos = node.get_publishers_info_by_topic(topic)
        return infos[0].qos_profile if infos else None

    # every publisher the test looks at discovered (on a slow host the 16 per-wheel ones come
    # later than the step topic's)
    probe.wait_until(lambda: offered(graph.STEP_TOPIC) and offered(graph.IRREGULARITY_TOPIC)
                     and offered(graph.contact_force_topic('axle1_left')), timeout_s=60.0)
    assert offered(graph.STEP_TOPIC).reliability == ReliabilityPolicy.BEST_EFFORT
    assert offered(graph.IRREGULARITY_TOPIC).reliability == ReliabilityPolicy.BEST_EFFORT
    assert offered(graph.contact_force_topic('axle1_left')).reliability == (
        ReliabilityPolicy.RELIABLE)  # not overridden
    # read-only; the service found within half a minute (discovery on a loaded host)
    assert probe.set_parameter(SIM, f'qos_overrides.{graph.STEP_TOPIC}.publisher.depth', 3,
                               timeout_s=30.0).successful is False
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}
    _no_tracebacks(graph_runner)
