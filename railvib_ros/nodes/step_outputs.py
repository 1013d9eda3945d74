"""The simulator node's outputs: the step record, its batches, the per-wheel topics, /clock.

Every output is published as CDR bytes serialized once (:mod:`railvib_ros.nodes.serialized`):
the record and the stamp are written straight into the messages' bytes. The per-step outputs go
only to topics with subscribers, looked at every :data:`TYPED_RECHECK_STEPS` steps.
"""
from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from railvib_ros.model.wheels import WHEEL_NAMES
from railvib_ros.model.follower import FollowedStep
from railvib_ros.nodes.common import CLOCK_QOS, LATCHED_QOS, stream_publisher
from railvib_ros.nodes.serialized import SerializedMessage, STAMP_FIELDS, step_record_message
from railvib_ros.protocol import graph
from railvib_ros.protocol.step_record import BATCH_LABEL, FIELD_COUNT, LAYOUT_JSON, LAYOUT_LABEL

__all__ = ['StepPublishers', 'TYPED_RECHECK_STEPS']

TYPED_RECHECK_STEPS = 100  # the outputs' subscriber counts are looked at this often


class StepPublishers:
    """The publishers of the simulator's per-step outputs on ``node`` (its parameters
    ``values``: publish_per_wheel, batch_steps, publish_clock)."""

    def __init__(self, node: Node, values: dict) -> None:
        self.typed_messages = 0   # per-wheel messages published (only while subscribed)
        self.step_publisher = stream_publisher(node, Float64MultiArray,
                                               graph.relative(graph.STEP_TOPIC))
        # the field names, once: the records carry only the layout's id
        self._layout_publisher = node.create_publisher(
            String, graph.relative(graph.STEP_LAYOUT_TOPIC), LATCHED_QOS)
        self._layout_publisher.publish(String(data=LAYOUT_JSON))
        # every output is published as CDR bytes serialized once (nodes/serialized.py): the
        # record is written straight into its message's bytes
        self._step_message, self._record = step_record_message()
        self._step_subscribed = True   # the step topic has a subscriber (_recheck_subscribers)
        self._stamp = Time()           # every stamped message holds this one Time
        self._clock_message = ClockMessage(clock=self._stamp)
        self._clock_published = False  # a step's time went out: repeat_clock may repeat it
        self._clock_publisher = (node.create_publisher(ClockMessage, graph.CLOCK_TOPIC,
                                                       CLOCK_QOS)
                                 if values['publish_clock'] else None)
        # the step records, one per message and in batches: a recorder takes one or the other
        self.record_publishers = [self.step_publisher]
        if values['batch_steps']:
            self._batch_publisher = stream_publisher(node, Float64MultiArray,
                                                     graph.relative(graph.STEP_BATCH_TOPIC))
            self.record_publishers.append(self._batch_publisher)
        self._wheel_publishers: list[tuple] = []
        self.typed_topics: list[str] = []      # resolved, for the recorders' progress
        # per wheel: hub acceleration subscribed, contact force subscribed
        self._typed_subscribed: list[tuple[bool, bool]] = []
        self._any_typed_subscribed = False
        for wheel in WHEEL_NAMES if values['publish_per_wheel'] else ():
            accel, force = AccelStamped(), WrenchStamped()
            accel.header.frame_id = force.header.frame_id = wheel
            publishers = (
                stream_publisher(node, AccelStamped,
                                 graph.relative(graph.hub_acceleration_topic(wheel))),
                SerializedMessage(accel, [*STAMP_FIELDS, 'accel.linear.z']),
                stream_publisher(node, WrenchStamped,
                                 graph.relative(graph.contact_force_topic(wheel))),
                SerializedMessage(force, [*STAMP_FIELDS, 'wrench.force.z']))
            self._wheel_publishers.append(publishers)
            self.typed_topics += [publishers[0].topic_name, publishers[2].topic_name]
        self.output_publishers = self.record_publishers + [
            publisher for publishers in self._wheel_publishers for publisher in publishers[::2]]

    @property
    def per_step_subscribed(self) -> bool:
        """A per-step output (the step topic, a per-wheel topic, /clock) has a subscriber (as
        last looked at)."""
        return (self._step_subscribed or self._any_typed_subscribed
                or self._clock_publisher is not None)

    def publish_step(self, step: FollowedStep, record: np.ndarray, stamp_ns: int) -> None:
        if step.step_index % TYPED_RECHECK_STEPS == 1:
            self._recheck_subscribers()
        if self._step_subscribed:
            self._record[:] = record  # the message's data buffer
            self.step_publisher.publish(self._step_message.serialized())
        self._stamp.sec, self._stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        if self._any_typed_subscribed:
            self._publish_typed(step)
        if self._clock_publisher is not None:
            self._clock_publisher.publish(self._clock_message)
            self._clock_published = True

    def repeat_clock(self) -> None:
        """Publish the last /clock time again (after a step's, from the stepping thread)."""
        if self._clock_publisher is not None and self._clock_published:
            self._clock_publisher.publish(self._clock_message)

    def publish_batch(self, records: np.ndarray) -> None:
        count = len(records)
        message = Float64MultiArray()
        message.layout.dim = [
            MultiArrayDimension(label=BATCH_LABEL, size=count, stride=count * FIELD_COUNT),
            MultiArrayDimension(label=LAYOUT_LABEL, size=FIELD_COUNT, stride=FIELD_COUNT)]
        message.data = array.array('d', records.tobytes())
        self._batch_publisher.publish(message)

    def _recheck_subscribers(self) -> None:
        # a publish nobody takes costs more than the model step (16 of them per step): the
        # per-step outputs go only to topics with subscribers, looked at every
        # TYPED_RECHECK_STEPS steps (a new subscriber gets its first message within as many)
        self._step_subscribed = self.step_publisher.get_subscription_count() > 0
        self._typed_subscribed = [
            (accel_pub.get_subscription_count() > 0, force_pub.get_subscription_count() > 0)
            for accel_pub, _, force_pub, _ in self._wheel_publishers]
        self._any_typed_subscribed = any(map(any, self._typed_subscribed))

    def _publish_typed(self, step: FollowedStep) -> None:
        accel = step.result.hub_acceleration_m_per_s2.tolist()
        force = step.result.contact_force_n.tolist()
        sec, nanosec = self._stamp.sec, self._stamp.nanosec
        for index, ((accel_pub, accel_msg, force_pub, force_msg), (to_accel, to_force)) in \
                enumerate(zip(self._wheel_publishers, self._typed_subscribed)):
            if to_accel:
                accel_msg.set(sec, nanosec, accel[index])
                accel_pub.publish(accel_msg.serialized())
                self.typed_messages += 1
            if to_force:
                force_msg.set(sec, nanosec, force[index])
                force_pub.publish(force_msg.serialized())
                self.typed_messages += 1
