"""bag_recorder over real DDS: record a published stream, stop with SIGINT, read the bag back."""
from __future__ import annotations

import time
from pathlib import Path

import pytest
from geometry_msgs.msg import AccelStamped
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from railvib_ros.protocol import graph, step_record, stream
from railvib_ros.harness.graph_runner import (
    GraphRunner, set_parameters, wait_for_node, wait_for_subscribers)
from railvib_ros.nodes.common import STREAM_QOS

N_STEPS = 300
N_CHUNKS = 30


def step_message(k: int) -> Float64MultiArray:
    """Aggregated step message ``k``: field i holds k + i / 100."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=step_record.LAYOUT_LABEL,
                                          size=step_record.FIELD_COUNT,
                                          stride=step_record.FIELD_COUNT)]
    msg.data = [k + i / 100 for i in range(step_record.FIELD_COUNT)]
    return msg


def chunk_message(c: int) -> Float64MultiArray:
    """Irregularity chunk ``c``: 10 samples of (index, position, left, right)."""
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=label, size=size, stride=stride)
        for label, size, stride in stream.chunk_layout(10)]
    msg.data = [v for i in range(10 * c, 10 * c + 10) for v in (i, i * 0.02, 1e-4, -1e-4)]
    return msg


def test_records_stream_and_closes_bag_on_sigint(graph_runner: GraphRunner, ros_node,
                                                 tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    recorder = graph_runner.start(graph.RECORDER_NODE, parameters={
        'bag_path': str(bag), 'step_records_from': 'step',
        'topics': [graph.STEP_TOPIC, graph.IRREGULARITY_TOPIC,
                   graph.hub_acceleration_topic('axle1_left')]})
    step_pub = ros_node.create_publisher(Float64MultiArray, graph.STEP_TOPIC, STREAM_QOS)
    chunk_pub = ros_node.create_publisher(Float64MultiArray, graph.IRREGULARITY_TOPIC,
                                          STREAM_QOS)
    for publisher in (step_pub, chunk_pub):
        wait_for_subscribers(publisher, 1, timeout_s=15.0)
    for k in range(N_STEPS):
        step_pub.publish(step_message(k))
        if k % 10 == 0:
            chunk_pub.publish(chunk_message(k // 10))
        time.sleep(0.001)
    time.sleep(1.0)  # reliable delivery of the tail before the recorder is stopped
    codes = graph_runner.stop()

    stderr = recorder.stderr()
    assert codes == {graph.RECORDER_NODE: 0}, stderr
    assert 'Traceback' not in stderr
    assert f'{N_STEPS + N_CHUNKS} messages' in stderr + recorder.stdout()
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {graph.STEP_TOPIC: N_STEPS, graph.IRREGULARITY_TOPIC: N_CHUNKS,
                          graph.hub_acceleration_topic('axle1_left'): 0}
        steps, chunks = [], []
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            (steps if connection.topic == graph.STEP_TOPIC else chunks).append(msg)
    assert [list(m.data) for m in steps] == [list(step_message(k).data) for k in range(N_STEPS)]
    assert [list(m.data) for m in chunks] == [
        list(chunk_message(c).data) for c in range(N_CHUNKS)]
    assert [d.label for d in chunks[0].layout.dim] == [
        'samples', 'index,position_m,left_m,right_m']


def batch_message(first: int, count: int,
                  layout_label: str = step_record.LAYOUT_LABEL) -> Float64MultiArray:
    """A step batch as the simulator publishes it: records ``first`` … ``first + count - 1``
    (fields as :func:`step_message`)."""
    msg = Float64MultiArray()
    width = step_record.FIELD_COUNT
    msg.layout.dim = [
        MultiArrayDimension(label=step_record.BATCH_LABEL, size=count, stride=count * width),
        MultiArrayDimension(label=layout_label, size=width, stride=width)]
    msg.data = [value for k in range(first, first + count) for value in step_message(k).data]
    return msg


def test_step_records_from_batches_are_the_step_topics_messages(
        graph_runner: GraphRunner, ros_node, tmp_path: Path) -> None:
    """step_records_from: step_batch (the default): each batch's records are written as the step
    topic's messages, one record each, with the simulator's step-topic layout; a batch of
    another layout is dropped and counted."""
    bag = tmp_path / 'bag'
    recorder = graph_runner.start(graph.RECORDER_NODE, parameters={
        'bag_path': str(bag), 'topics': [graph.STEP_TOPIC]})
    publisher = ros_node.create_publisher(Float64MultiArray, graph.STEP_BATCH_TOPIC, STREAM_QOS)
    wait_for_subscribers(publisher, 1, timeout_s=15.0)
    publisher.publish(batch_message(1, 100))
    publisher.publish(batch_message(101, 3, layout_label=step_record.LEGACY_FIELDS_LABEL))
    publisher.publish(batch_message(101, 37))
    time.sleep(1.0)  # reliable delivery of the tail before the recorder is stopped
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0}
    output = recorder.stderr() + recorder.stdout()
    assert 'Traceback' not in output
    assert '1 step batch(es) of another layout dropped' in output
    with AnyReader([bag]) as reader:
        messages = [reader.deserialize(raw, connection.msgtype)
                    for connection, _, raw in reader.messages()]
        assert [c.topic for c in reader.connections] == [graph.STEP_TOPIC]
    assert [list(m.data) for m in messages] == [list(step_message(k).data)
                                                for k in range(1, 138)]
    assert {tuple((d.label, d.size, d.stride) for d in m.layout.dim) for m in messages} == {
        ((step_record.LAYOUT_LABEL, step_record.FIELD_COUNT, step_record.FIELD_COUNT),)}


def test_type_hash_matches_rclpy(graph_runner: GraphRunner, ros_node, tmp_path: Path) -> None:
    """The bag's RIHS01 hashes (rosbags type store) equal the ones rclpy publishes with."""
    bag = tmp_path / 'bag'
    graph_runner.start(graph.RECORDER_NODE, parameters={
        'bag_path': str(bag), 'step_records_from': 'step',
        'topics': [graph.STEP_TOPIC, graph.hub_acceleration_topic('axle1_left')]})
    publishers = [ros_node.create_publisher(Float64MultiArray, graph.STEP_TOPIC, STREAM_QOS),
                  ros_node.create_publisher(AccelStamped,
                                            graph.hub_acceleration_topic('axle1_left'),
                                            STREAM_QOS)]
    for publisher in publishers:
        wait_for_subscribers(publisher, 1, timeout_s=15.0)
    offered = {p.topic_name: str(ros_node.get_publishers_info_by_topic(p.topic_name)[0]
                                 .topic_type_hash) for p in publishers}
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0}
    with AnyReader([bag]) as reader:
        assert {c.topic: c.digest for c in reader.connections} == offered


def test_parameters_are_read_only(graph_runner: GraphRunner, tmp_path: Path) -> None:
    """set_parameters over the service: a read-only parameter is refused with a reason."""
    graph_runner.start(graph.RECORDER_NODE, parameters={'bag_path': str(tmp_path / 'bag')})
    context = graph_runner.client_context()
    wait_for_node(graph.RECORDER_NODE, context=context, timeout_s=15.0)
    (result,) = set_parameters(graph.RECORDER_NODE, {'qos_depth': 5}, 10.0, context=context)
    assert not result.successful
    assert 'read-only' in result.reason.lower() or 'read only' in result.reason.lower()
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0}


@pytest.mark.parametrize('override, message', [
    ({'topics': ['/not/a/topic']}, 'not a railvib_ros topic: /not/a/topic'),
    ({'storage': 'zip'}, "storage must be one of mcap, sqlite3, got 'zip'"),
    ({'bag_path': '.'}, 'exists already, not overwriting'),     # the working directory
    ({'bag_path': '/proc/railvib_bag'}, 'bag_path: [Errno 2]'),
    ({'topics': []}, 'topics: nothing to record'),
])
def test_config_error_is_one_line_and_exit_2(start_up, tmp_path: Path, override: dict,
                                             message: str) -> None:
    # the executable's entry point in the test process (the process: the test below)
    code, lines = start_up(graph.RECORDER_NODE, {'bag_path': str(tmp_path / 'bag'), **override})
    assert code == 2 and len(lines) == 1 and message in lines[0], (code, lines)
    assert lines[0].startswith(f'{graph.RECORDER_NODE}: error: '), lines
    assert not (tmp_path / 'bag').exists()  # no bag begun


def test_config_error_ends_the_process_with_one_line_and_exit_2(
        graph_runner: GraphRunner, tmp_path: Path) -> None:
    node = graph_runner.start(graph.RECORDER_NODE, parameters={
        'bag_path': str(tmp_path / 'bag'), 'storage': 'zip'})
    assert node.process.wait(timeout=60) == 2
    lines = node.stderr().strip().splitlines()
    message = "storage must be one of mcap, sqlite3, got 'zip'"
    assert len(lines) == 1 and message in lines[0], lines
    assert lines[0].startswith(f'{graph.RECORDER_NODE}: error: '), lines
    assert not (tmp_path / 'bag').exists()


def test_mcap_ros2_support_decodes_the_bag(graph_runner: GraphRunner, ros_node,
                                           tmp_path: Path) -> None:
    """The MCAP file carries schemas that mcap-ros2-support decodes (optional package)."""
    reader_module = pytest.importorskip('mcap_ros2.reader',
                                        reason='mcap-ros2-support not installed (optional)')
    bag = tmp_path / 'bag'
    graph_runner.start(graph.RECORDER_NODE, parameters={
        'bag_path': str(bag), 'topics': [graph.STEP_TOPIC], 'step_records_from': 'step'})
    step_pub = ros_node.create_publisher(Float64MultiArray, graph.STEP_TOPIC, STREAM_QOS)
    wait_for_subscribers(step_pub, 1, timeout_s=15.0)
    for k in range(5):
        step_pub.publish(step_message(k))
    time.sleep(0.5)
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0}
    (mcap_file,) = bag.glob('*.mcap')
    decoded = [list(m.ros_msg.data) for m in reader_module.read_ros2_messages(str(mcap_file))]
    assert decoded == [list(step_message(k).data) for k in range(5)]


def test_use_sim_time_without_clock_is_counted_and_warned(graph_runner: GraphRunner, ros_node,
                                                          tmp_path: Path) -> None:
    """With use_sim_time and no /clock every stamp is 0: the recorder says so, not silently."""
    bag = tmp_path / 'bag'
    recorder = graph_runner.start(graph.RECORDER_NODE, parameters={
        'bag_path': str(bag), 'topics': [graph.STEP_TOPIC], 'use_sim_time': True,
        'step_records_from': 'step'})
    step_pub = ros_node.create_publisher(Float64MultiArray, graph.STEP_TOPIC, STREAM_QOS)
    wait_for_subscribers(step_pub, 1, timeout_s=15.0)
    for k in range(20):
        step_pub.publish(step_message(k))
    time.sleep(1.0)
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0}
    stderr = recorder.stderr()
    assert 'stamped 0: use_sim_time is set and no /clock has arrived' in stderr
    assert '20 stamped 0 (no /clock)' in stderr
    with AnyReader([bag]) as reader:
        assert [stamp for _, stamp, _ in reader.messages()] == [0] * 20


def test_step_records_from_batches_without_batches_is_warned(graph_runner: GraphRunner,
                                                             ros_node, tmp_path: Path) -> None:
    """A step topic published without its batches (a simulator with batch_steps: 0) while the
    recorder takes the records from the batches: the recorder says what to set."""
    recorder = graph_runner.start(graph.RECORDER_NODE, parameters={
        'bag_path': str(tmp_path / 'bag'), 'topics': [graph.STEP_TOPIC]})
    ros_node.create_publisher(Float64MultiArray, graph.STEP_TOPIC, STREAM_QOS)
    deadline = time.monotonic() + 20.0
    while 'batch_steps > 0' not in recorder.stderr() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert graph_runner.stop() == {graph.RECORDER_NODE: 0}
    assert (f'{graph.STEP_TOPIC} is published but {graph.STEP_BATCH_TOPIC} is not'
            in recorder.stderr())
