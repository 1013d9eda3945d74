"""``bag_recorder``: record graph topics, as raw CDR, into a rosbag2 bag (MCAP, metadata v9).

Subscriptions are ``raw=True``: the CDR bytes go straight to :class:`rosbags.rosbag2.Writer`
without deserialisation, stamped with the node clock at reception (wall time, or ``/clock`` with
``use_sim_time``; a message that arrives before the first ``/clock`` is stamped 0, counted and
warned about). Message definitions come from the rosbags ``ROS2_KILTED`` type store, so
``rosbags.highlevel.AnyReader`` and ``mcap-ros2-support`` can decode the bag. SIGINT/SIGTERM
closes the bag (index and ``metadata.yaml`` written) and logs the per-topic message counts.
The bag is written crash-safe (:class:`railvib_ros.recording.CrashSafeWriter`): every
``checkpoint_period_s`` of wall time what was received is put on disk and ``metadata.yaml`` kept
current, so after a kill -9 ``bag_repair`` (or ``analyze --repair``) recovers all but the last
checkpoint period. For flow control (:mod:`railvib_ros.protocol.flow`) it reports, for every step
topic, the run id and step index of the last record received, and for every per-wheel topic the
stamp of the last message: a lock-step simulator never gets more than ``OUTPUT_WINDOW_STEPS``
ahead of it on any of them, so a slow recorder slows the run instead of losing messages.

A step topic's records are taken from the simulator's batches beside it
(``step_records_from: step_batch``, the default; the simulator's ``batch_steps``) and written
one record per message, as the simulator publishes them on the step topic: the bag is the
same, and the recorder takes 1 message where it took ``batch_steps`` (lock-step runs at many
times real time would otherwise be the recorder's speed).

Parameters (all read-only, from ``config/nodes.yaml`` section ``bag_recorder``):
    bag_path (string): bag directory to create; empty → ``rosbag2_<UTC time>`` in the cwd.
    topics (string[]): topics to record; every one a topic of railvib_ros.protocol.graph,
        relative (in the recorder's namespace, through remaps) or resolved
        (``/car2/railvib/vehicle/step``).
    record_typed_topics (bool): also record the 16 per-wheel typed topics.
    step_records_from (string): ``step_batch`` (the records of a step topic from its batches)
        or ``step`` (the step topic's own messages).
    storage (string): ``mcap`` or ``sqlite3``.
    qos_depth (int): subscription history depth (messages), 1 … 100000.
    executor (string): ``events`` (EventsExecutor) or ``single`` (SingleThreadedExecutor).
    checkpoint_period_s (double): at most this much wall time of messages is lost on kill -9.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, cast

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import WriterError
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import Float64MultiArray, String

from railvib_ros.protocol import graph
from railvib_ros.errors import ConfigError
from railvib_ros.protocol.flow import recorder_report, REPORT_PERIOD_S
from railvib_ros.nodes.common import (
    ExecutorKind, fail_node, LATCHED_QOS, log_at_exit, quiet_at_shutdown, run_node, STREAM_QOS,
    throttled_warning)
from railvib_ros.nodes.parameters import (
    declare_parameters, node_defaults, ParameterSpec, refuse_unknown_parameters)
from railvib_ros.protocol.health import ERROR, Health, recorder_health
from railvib_ros.nodes.diagnostics import DiagnosticsPublisher
from railvib_ros.nodes.readiness import ReadinessReporter
from railvib_ros.nodes.serialized import header_stamp_ns, step_record_message
from railvib_ros.recording import CrashSafeWriter, STORAGES
from railvib_ros.protocol.step_record import (
    BATCH_LABEL, FIELD_COUNT, LAYOUT_LABEL, run_and_step_of)

__all__ = ['BagRecorder', 'DIAGNOSTICS_PERIOD_S', 'EXECUTORS', 'main', 'message_class', 'SPECS']

EXECUTORS = {kind.value: kind for kind in ExecutorKind}
DIAGNOSTICS_PERIOD_S = 1.0


def message_class(type_name: str) -> type:
    """Return the rclpy message class of ``type_name`` (``pkg/msg/Type``).

    Raises:
        ConfigError: if the name is malformed or the package cannot be imported.
    """
    package, kind, name = (type_name.split('/') + ['', '', ''])[:3]
    if kind != 'msg' or not package or not name:
        raise ConfigError(f'bad message type name {type_name!r}')
    try:
        module = __import__(f'{package}.msg', fromlist=[name])
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise ConfigError(f'message type {type_name} is not available') from None


SPECS = (
    ParameterSpec('bag_path', str, 'bag directory to create ("" = rosbag2_<UTC time> in cwd)'),
    ParameterSpec('topics', list, 'graph topics to record; relative names resolve in the '
                  'namespace, each is recorded under its resolved name'),
    ParameterSpec('record_typed_topics', bool,
                  'also record the 16 per-wheel AccelStamped/WrenchStamped topics'),
    ParameterSpec('step_records_from', str, 'where a step topic\'s records come from: '
                  'step_batch (the simulator\'s batches beside it, written one record per '
                  'message: the same bag from a fraction of the messages; needs the simulator\'s '
                  'batch_steps > 0) or step (every step message)',
                  choices=('step_batch', 'step')),
    ParameterSpec('storage', str, 'bag storage', choices=tuple(STORAGES)),
    ParameterSpec('qos_depth', int, 'subscription history depth (messages)', low=1,
                  high=100000),
    ParameterSpec('executor', str, 'rclpy executor', choices=tuple(EXECUTORS)),
    ParameterSpec('checkpoint_period_s', float, 'wall time between putting the received '
                  'messages on disk (s): what a kill -9 can lose', low=0.01, high=10.0),
)


class BagRecorder(Node):
    """Node that writes every message of the configured topics to one bag.

    Raises (from the constructor):
        ConfigError: unknown topic, unknown storage/executor name, or the bag path exists.
        rclpy.exceptions.ParameterException: a parameter override has the wrong type or range.
    """

    def __init__(self) -> None:
        """Declare parameters, open the bag and subscribe."""
        super().__init__(graph.RECORDER_NODE)
        values = declare_parameters(self, SPECS, node_defaults(graph.RECORDER_NODE))
        refuse_unknown_parameters(self)
        bag_path, topics, typed = (values['bag_path'], values['topics'],
                                   values['record_typed_topics'])
        storage, depth, executor = values['storage'], values['qos_depth'], values['executor']
        self.executor_kind = EXECUTORS[executor]
        # relative names resolve in the recorder's namespace (and through remaps); a topic is
        # recorded under its resolved name
        given = list(dict.fromkeys(list(topics) + (
            [graph.relative(t) for t in graph.TYPED_TOPICS] if typed else [])))
        known = {topic: type_name for topic in given
                 if (type_name := graph.topic_type(topic)) is not None}
        unknown = [topic for topic in given if topic not in known]
        if unknown:
            raise ConfigError(f'topics: not a railvib_ros topic: {", ".join(unknown)}')
        if not given:
            raise ConfigError('topics: nothing to record')
        types = {self.resolve_topic_name(topic): type_name for topic, type_name in known.items()}
        wanted = list(types)
        classes = {topic: message_class(types[topic]) for topic in wanted}
        path = Path(bag_path or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S', time.gmtime()))
        self.bag_path = path
        self.unclocked_messages = 0
        self.malformed_batches = 0
        self.write_error = ''   # why the bag could not be written (then the node ends)
        try:
            self._writer = CrashSafeWriter(path, storage)
        except (WriterError, OSError) as exc:  # exists already, or cannot be created
            raise ConfigError(f'bag_path: {exc}') from None
        typestore = get_typestore(Stores.ROS2_KILTED)
        qos = QoSProfile(history=STREAM_QOS.history, depth=depth,
                         reliability=STREAM_QOS.reliability, durability=STREAM_QOS.durability)
        # a latched topic's last message is recorded whenever the recorder started
        # flow control (railvib_ros.protocol.flow): how far each step topic's records have come in
        self._last_steps: dict[str, tuple[int, int]] = {}
        self._last_stamps: dict[str, int] = {}     # and the per-wheel outputs' stamps (ns)
        self._reported_at = 0.0
        # reported from the step records' callback (no further timer: the events executor
        # has been seen to abort at shutdown with many short timers)
        self._progress_publisher = self.create_publisher(String, graph.PROGRESS_TOPIC, 10)
        from_batches = values['step_records_from'] == 'step_batch'
        self._unbatched: list[str] = []  # step topics recorded from their batches
        for topic in wanted:
            connection = self._writer.add_connection(topic, types[topic], typestore)
            kind = graph.root_name(topic)
            if kind == graph.STEP_TOPIC and from_batches:
                self.create_subscription(classes[topic], graph.step_batch_topic(topic),
                                         self._unbatching_callback(connection, topic=topic),
                                         qos, raw=True)
                self._unbatched.append(topic)
                continue
            self.create_subscription(classes[topic], topic, self._writer_callback(
                                         connection, topic=topic, kind=kind),
                                     LATCHED_QOS if kind in graph.LATCHED_TOPICS else qos,
                                     raw=True)
        # wall time, so that checkpoints go on with use_sim_time and no /clock
        checkpoint = self._guarded(self._writer.checkpoint)
        # (no parameter: rclpy passes a timer callback that takes one its TimerInfo)
        self.create_timer(values['checkpoint_period_s'], lambda: checkpoint(),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        ReadinessReporter(self)
        self._diagnostics = DiagnosticsPublisher(self)
        self._reported_unclocked = 0
        self.create_timer(DIAGNOSTICS_PERIOD_S, quiet_at_shutdown(self, self._publish_diagnostics),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'recording {len(wanted)} topics to {path} ({storage})')

    def _publish_diagnostics(self) -> None:
        self._warn_if_no_batches()
        self._diagnostics.publish(recorder_health(
            self._writer.counts, self.unclocked_messages, self._reported_unclocked))
        self._reported_unclocked = self.unclocked_messages

    def _report_progress(self) -> None:
        # at most every REPORT_PERIOD_S; a recorder that receives nothing goes stale (FRESH_S)
        # and holds no simulator back
        now = time.monotonic()
        if now - self._reported_at >= REPORT_PERIOD_S:
            self._reported_at = now
            self._progress_publisher.publish(String(data=recorder_report(
                self.get_fully_qualified_name(), self._last_steps, self._last_stamps)))

    def _log_stamp_ns(self) -> int:
        stamp_ns = self.get_clock().now().nanoseconds
        if not stamp_ns:  # use_sim_time, and no /clock yet (wall time is never 0)
            self.unclocked_messages += 1
            throttled_warning(self, f'{self.unclocked_messages} message(s) stamped 0: '
                              'use_sim_time is set and no /clock has arrived (start the '
                              'simulator with publish_clock:=true)')
        return stamp_ns

    def _guarded(self, callback: Callable[..., None]) -> Callable[..., None]:
        """``callback`` that turns a failed write of the bag (a full disk, a lost drive) into
        the node's end: one fatal line and an ERROR on /diagnostics, then the bag is closed as
        far as it goes (run_node, close()) and the process exits 1."""
        def run(*arguments: Any) -> None:
            if self.write_error:
                return
            try:
                callback(*arguments)
            except OSError as exc:
                self.write_error = f'{self.bag_path}: {exc.strerror or exc}'
                self._diagnostics.publish(Health(ERROR, f'bag write failed: {self.write_error}',
                                                 {}))
                fail_node(self, f'cannot write the bag: {self.write_error}; stopping (repair a '
                          f'copy elsewhere: railvib bag-repair {self.bag_path} --output DIR)')

        return run

    def _writer_callback(self, connection: Any, *, topic: str,
                         kind: str | None) -> Callable[[bytes], None]:
        write, log_stamp_ns = self._guarded(self._writer.write), self._log_stamp_ns
        last_steps, last_stamps = self._last_steps, self._last_stamps
        steps, stamped = kind == graph.STEP_TOPIC, kind in graph.TYPED_TOPICS

        def on_message(data: bytes) -> None:
            write(connection, log_stamp_ns(), data)
            if steps:
                last_steps[topic] = run_and_step_of(data)
                self._report_progress()
            elif stamped:
                last_stamps[topic] = header_stamp_ns(data)
                self._report_progress()

        return on_message

    def _unbatching_callback(self, connection: Any, *, topic: str) -> Callable[[bytes], None]:
        # a batch of step records is written as the step topic's messages, one per record,
        # each as the simulator publishes it on the step topic (logged at the batch's arrival)
        write, log_stamp_ns = self._guarded(self._writer.write), self._log_stamp_ns
        last_steps = self._last_steps
        record_message, record = step_record_message()

        def on_batch(data: bytes) -> None:
            batch = deserialize_message(data, Float64MultiArray)
            labels = [dim.label for dim in batch.layout.dim]
            rows = np.frombuffer(batch.data, dtype=float)
            if labels != [BATCH_LABEL, LAYOUT_LABEL] or not rows.size or rows.size % FIELD_COUNT:
                self.malformed_batches += 1
                throttled_warning(self, f'{self.malformed_batches} step batch(es) of another '
                                  f'layout dropped (labels {labels}, {rows.size} values)')
                return
            stamp_ns = log_stamp_ns()
            for row in rows.reshape(-1, FIELD_COUNT):
                record[:] = row
                write(connection, stamp_ns, record_message.serialized())
            last_steps[topic] = run_and_step_of(data)
            self._report_progress()

        return on_batch

    def _warn_if_no_batches(self) -> None:
        # a simulator with batch_steps: 0 publishes no batches: its records would be lost
        for step_topic in self._unbatched:
            batch_topic = graph.step_batch_topic(step_topic)
            if (self.count_publishers(step_topic) and not self.count_publishers(batch_topic)):
                throttled_warning(self, f'{step_topic} is published but {batch_topic} is not, '
                                  'and its records are taken from the batches: give the '
                                  'simulator batch_steps > 0, or the recorder '
                                  'step_records_from: step', period_s=10.0)

    def close(self) -> None:
        """Close the bag (index, ``metadata.yaml``) and log the per-topic counts."""
        try:
            self._writer.close()
        except OSError as exc:  # the disk is still full: what is on it stays repairable
            log_at_exit(self, f'could not close {self.bag_path}: {exc.strerror or exc} '
                        f'(railvib bag-repair {self.bag_path} --output DIR)')
            return
        counts = self._writer.counts
        total = sum(counts.values())
        detail = ', '.join(f'{topic}={count}' for topic, count in counts.items())
        if self.unclocked_messages:
            detail += f'; {self.unclocked_messages} stamped 0 (no /clock)'
        if self.malformed_batches:
            detail += f'; {self.malformed_batches} step batch(es) of another layout dropped'
        log_at_exit(self, f'closed {self.bag_path}: {total} messages ({detail})')


def main() -> int:
    """Console script ``bag_recorder``: exit 0 on SIGINT/SIGTERM, 2 on a config error."""
    return run_node(BagRecorder, executor_kind=lambda node: cast(BagRecorder, node).executor_kind)


if __name__ == '__main__':
    raise SystemExit(main())
