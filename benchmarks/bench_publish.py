"""Cost of one publish: a message converted by rclpy against its CDR bytes serialized once.

The simulator's outputs (the step record and the 16 per-wheel ``AccelStamped`` /
``WrenchStamped``) are published as bytes from a :class:`railvib_ros.nodes.serialized.
SerializedMessage`. This measures, in one process and interleaved, the wall and CPU time per
publish of each message both ways — the typed message with its changing fields set, and the
template with the same fields written — with the ``bag_recorder`` (a separate process,
own domain) subscribed to every topic and writing a bag, as in the graph. It prints the
microseconds per publish and the ratio, and the messages the bag holds against those sent.

Run with ``.venv/bin/python benchmarks/bench_publish.py [--messages 2000] [--rounds 5]``.
"""
from __future__ import annotations

import argparse
import array
import operator
import tempfile
import time
from pathlib import Path

import rclpy
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from railvib_ros.protocol import graph
from railvib_ros.harness.graph_runner import GraphRunner, wait_for_subscribers
from railvib_ros.nodes.common import STREAM_QOS
from railvib_ros.nodes.serialized import SerializedMessage, STAMP_FIELDS
from railvib_ros.protocol.step_record import FIELD_COUNT, LAYOUT_LABEL


def _stamped(publisher, message, value_path: str) -> tuple:
    """(publisher, typed publish(k), serialized publish(k)) of a stamped per-wheel message."""
    template = SerializedMessage(message, [*STAMP_FIELDS, value_path])
    parent, name = value_path.rsplit('.', 1)
    holder = operator.attrgetter(parent)(message)

    def typed(k: int) -> None:
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(k * 10 ** 6, 10 ** 9)
        setattr(holder, name, 0.1 * k)
        publisher.publish(message)

    def serialized(k: int) -> None:
        template.set(*divmod(k * 10 ** 6, 10 ** 9), 0.1 * k)
        publisher.publish(template.serialized())

    return publisher, typed, serialized


def _cases(node) -> dict:
    """Per message kind: (publisher, typed publish(k), serialized publish(k))."""
    step = Float64MultiArray()
    step.layout.dim = [MultiArrayDimension(label=LAYOUT_LABEL, size=FIELD_COUNT,
                                           stride=FIELD_COUNT)]
    step.data = array.array('d', bytes(8 * FIELD_COUNT))
    record = step.data
    template = SerializedMessage(step, [])
    record_view = template.trailing_float64('data')
    step_pub = node.create_publisher(Float64MultiArray, graph.STEP_TOPIC, STREAM_QOS)

    def typed_step(k: int) -> None:
        record[1] = float(k)
        step_pub.publish(step)

    def serialized_step(k: int) -> None:
        record_view[1] = float(k)
        step_pub.publish(template.serialized())

    accel, force = AccelStamped(), WrenchStamped()
    accel.header.frame_id = force.header.frame_id = graph.WHEELS[0]
    return {'step record': (step_pub, typed_step, serialized_step),
            'AccelStamped': _stamped(node.create_publisher(
                AccelStamped, graph.hub_acceleration_topic(graph.WHEELS[0]), STREAM_QOS),
                accel, 'accel.linear.z'),
            'WrenchStamped': _stamped(node.create_publisher(
                WrenchStamped, graph.contact_force_topic(graph.WHEELS[0]), STREAM_QOS),
                force, 'wrench.force.z')}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--messages', type=int, default=2000, help='per round and way')
    parser.add_argument('--rounds', type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as work, GraphRunner(log_dir=Path(work)) as runner:
        bag = Path(work) / 'bag'
        runner.start(graph.RECORDER_NODE, parameters={
            'bag_path': str(bag), 'record_typed_topics': True})
        context = runner.client_context()
        node = rclpy.create_node('bench_publish', context=context)
        cases = _cases(node)
        topics = [publisher.topic_name for publisher, _, _ in cases.values()]
        for publisher, _, _ in cases.values():
            wait_for_subscribers(publisher, 1, timeout_s=20.0)
        time.sleep(0.5)
        best: dict[tuple[str, str], tuple[float, float]] = {}
        sent = 0
        for _ in range(args.rounds):
            for name, (_, *ways) in cases.items():
                for way, publish in zip(('typed', 'serialized'), ways):
                    wall0, cpu0 = time.perf_counter(), time.process_time()
                    for k in range(args.messages):
                        publish(sent + k)
                    wall = (time.perf_counter() - wall0) / args.messages
                    cpu = (time.process_time() - cpu0) / args.messages
                    previous = best.get((name, way), (float('inf'), float('inf')))
                    best[name, way] = (min(previous[0], wall), min(previous[1], cpu))
                    sent += args.messages
                    time.sleep(0.2)     # let the recorder drain between the measurements
        time.sleep(2.0)
        node.destroy_node()
        runner.stop()
        with AnyReader([bag]) as reader:
            counts = {c.topic: c.msgcount for c in reader.connections}
    print(f'{"message":14s} {"typed µs":>9s} {"(CPU)":>7s} {"serialized µs":>14s} {"(CPU)":>7s}'
          f' {"typed / serialized":>19s}   best of {args.rounds} rounds × {args.messages}')
    for name in cases:
        typed, serialized = best[name, 'typed'], best[name, 'serialized']
        print(f'{name:14s} {1e6 * typed[0]:9.1f} {1e6 * typed[1]:7.1f} '
              f'{1e6 * serialized[0]:14.1f} {1e6 * serialized[1]:7.1f} '
              f'{typed[0] / serialized[0]:19.2f}')
    received = sum(counts.get(topic, 0) for topic in topics)
    print(f'in the bag: {received} of {sent} messages sent')


if __name__ == '__main__':
    main()
