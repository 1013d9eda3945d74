"""``vehicle_simulator``: the 25-DOF model stepped at 1 kHz on the irregularity stream.

Subscribes to the irregularity stream, maps it to each wheel's track position, steps the core
:class:`~railvib_ros.model.simulator.VehicleSimulator` on a dedicated thread and publishes per
step the aggregated step record, and (optionally) one AccelStamped per hub and one
WrenchStamped per contact. Their stamps (``stamp_source``): ``ros_clock`` = the node's ROS
clock at the first step plus simulation time since, so 1 ms apart and on the clock of the
other sensors (after a wait or skip that left them more than ``max_catch_up_s`` behind that
clock they jump to it); ``simulation`` = simulation time from 0. ``/clock`` carries the same
times. ``elastic_layer_stiffness_n_per_m`` and
``elastic_layer_damping_n_s_per_m`` change live. Pacing: ``realtime`` (model time locked to the
wall clock, late steps caught up and counted; without input the model waits, counted as a
starvation, and the schedule restarts when input is back) or ``lockstep`` (one step per input
sample). After a stall, realtime catches up at most ``max_catch_up_rate`` x real time, so
that depth-10 subscribers (``ros2 bag record``, ``ros2 topic echo``) keep up with the burst.
"""
from __future__ import annotations

import array
import collections
import dataclasses
import json
import queue
import random
import threading
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from railvib_ros.protocol import graph
from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.protocol.flow import OUTPUT_WINDOW_STEPS, REPEAT_S, REPORT_PERIOD_S, \
    simulator_report
from railvib_ros.model.assembly import WHEEL_NAMES
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.follower import FollowedStep, TrackFollower
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.nodes.common import (
    CLOCK_QOS, LATCHED_QOS, log_at_exit, ProgressListener, quiet_at_shutdown, run_node,
    run_until_shutdown, STREAM_QOS, stream_publisher, throttled_warning)
from railvib_ros.nodes.parameters import (
    check_parameter_changes, declare_parameters, node_defaults, numeric_forms_of, ParameterSpec,
    refuse_unknown_parameters)
from railvib_ros.nodes.diagnostics import DiagnosticsPublisher
from railvib_ros.runtime.pacing import RealTimeSchedule
from railvib_ros.nodes.readiness import ReadinessGate, ReadinessReporter
from railvib_ros.protocol.health import simulator_health
from railvib_ros.runtime.transient import TransientWatch
from railvib_ros.nodes.serialized import SerializedMessage, STAMP_FIELDS, step_record_message
from railvib_ros.protocol.step_record import (
    BATCH_LABEL, encode_record, FIELD_COUNT, LAYOUT_JSON, LAYOUT_LABEL)
from railvib_ros.protocol.stream import StreamMonitor, Verdict
from railvib_ros.track.defects import wheel_flat_from_text

__all__ = ['DAMPING', 'LIVE_SPECS', 'LOCKSTEP_BATCH_STEPS', 'LoopCounters', 'main',
           'MATCH_TIMEOUT_S', 'NODE_NAME', 'RAMP', 'SPECS', 'STIFFNESS', 'TYPED_RECHECK_STEPS',
           'VehicleSimulatorNode', 'WAIT_REPORT_S']

NODE_NAME = graph.SIMULATOR_NODE
MATCH_TIMEOUT_S = 2.0  # longest wait for discovered subscribers to match before step 1
WAIT_REPORT_S = 2.0    # waiting longer for wait_for_nodes is logged (every 5 s)
TYPED_RECHECK_STEPS = 100  # the typed topics' subscriber counts are looked at this often
# lock-step maps up to this many queued steps' samples at once (a live Ks3 change applies
# between two such batches)
LOCKSTEP_BATCH_STEPS = 100
STIFFNESS = 'elastic_layer_stiffness_n_per_m'
DAMPING = 'elastic_layer_damping_n_s_per_m'
RAMP = 'stiffness_ramp_s'
# the preset supplies these two defaults; everything else comes from config/nodes.yaml
LIVE_SPECS = (
    ParameterSpec(STIFFNESS, float, 'elastic-layer stiffness Ks3 per wheel (N/m); live',
                  read_only=False, low=1.0e2, high=1.0e10),
    ParameterSpec(DAMPING, float, 'elastic-layer damping Cs3 per wheel (N·s/m); live',
                  read_only=False, low=0.0, high=1.0e7),
)
SPECS = (
    ParameterSpec('vehicle_preset', str, 'vehicle preset of vehicle.yaml ("" = default)'),
    ParameterSpec('track_support', str, 'the track under each wheel, of vehicle.yaml\'s '
                  'track_supports ("" = default_track_support)'),
    ParameterSpec('vehicle_config_file', str, 'vehicle YAML ("" = the package\'s own)'),
    ParameterSpec('pacing', str, 'realtime: locked to the wall clock; lockstep: one step '
                  'per input sample', choices=('realtime', 'lockstep')),
    ParameterSpec('scheme', str, 'named scheme of vehicle.yaml, e.g. paper ("" = the '
                  'accurate defaults)'),
    ParameterSpec('substeps', int, 'model sub-steps per 1 ms output step (0 = vehicle.yaml)',
                  low=0, high=100),
    ParameterSpec('input_samples_per_step', int, 'stream samples per output step: 1 '
                  'or equal to substeps (a stream at the sub-step rate)', low=1, high=100),
    ParameterSpec('rail_reconstruction', str, 'the rail between its samples ("" = '
                  'vehicle.yaml)', choices=('', 'quintic_spline', 'linear')),
    ParameterSpec('contact_model', str, 'wheel-rail contact ("" = vehicle.yaml)',
                  choices=('', 'linear', 'hertz')),
    ParameterSpec('integrator', str, 'time integrator ("" = vehicle.yaml)',
                  choices=('', 'newmark', 'exact')),
    ParameterSpec('publish_per_wheel', bool, 'publish the 16 typed per-wheel topics'),
    ParameterSpec('batch_steps', int, 'also publish the step records in batches of this many '
                  'on the step-batch topic (0 = not)', low=0, high=10000),
    ParameterSpec('publish_clock', bool, 'publish the step times (stamp_source) on /clock'),
    ParameterSpec('stamp_source', str, 'header stamps: ros_clock (the node clock at the '
                  'schedule start + simulation time) or simulation (from 0)',
                  choices=('ros_clock', 'simulation')),
    ParameterSpec('max_bridge_s', float, 'longest gap in the stream (s of samples) bridged '
                  'smoothly; a longer one begins a new segment', low=0.0, high=1.0),
    ParameterSpec('wait_for_nodes', list, 'take the first step once these nodes are matched '
                  'with the outputs both ways (railvib_ros.protocol.readiness): a simulator '
                  'started into a running stream loses no step to a late match; [] = at once'),
    ParameterSpec('wheel_flats', list, 'wheel flats, each "<wheel> length_m=… [start_m=…]" (a '
                  'fresh flat, a chord) or "… shape=rounded [depth_m=…]" (a worn one; '
                  'railvib_ros.track.defects)'),
    ParameterSpec('max_queue_s', float, 'input kept waiting at most this long (s); older '
                  'samples are dropped and counted', low=0.01, high=600.0),
    ParameterSpec('max_catch_up_s', float, 'realtime: a loop later than this (s) skips the '
                  'missed steps instead of catching up, and counts them', low=0.001, high=10.0),
    ParameterSpec('max_catch_up_rate', float, 'realtime: steps after a stall run at most this '
                  'many times real time', low=1.0, high=1000.0),
    ParameterSpec('status_period_s', float, 'period of the status message (s, wall clock)',
                  low=0.05, high=60.0),
    ParameterSpec(RAMP, float, 'a live Ks3/Cs3 change is spread over this time (s; 0 = at '
                  'once); live', read_only=False, low=0.0, high=60.0),
)


@dataclasses.dataclass
class LoopCounters:
    """What the stepping loop counts (reported on the status topic and at exit)."""

    steps: int = 0
    starvations: int = 0
    starved_s: float = 0.0
    waiting_since: float | None = None
    dropped_samples: int = 0
    stiffness_changes: int = 0
    change_transients: int = 0
    typed_messages: int = 0        # per-wheel messages published (only while subscribed)
    parameter_requests: int = 0    # set-parameters requests, taken or refused
    parameter_changes: int = 0     # the ones taken


class VehicleSimulatorNode(Node):
    """ROS adapter of the vehicle model (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        values = declare_parameters(self, SPECS, node_defaults(NODE_NAME))
        config = load_vehicle_config(values['vehicle_config_file'] or None)
        params = config.preset(values['vehicle_preset'] or None,
                               track_support=values['track_support'] or None)
        settings = config.settings(scheme=values['scheme'], substeps=values['substeps'],
                                   contact_model=values['contact_model'],
                                   integrator=values['integrator'],
                                   rail_reconstruction=values['rail_reconstruction'])
        live = declare_parameters(self, LIVE_SPECS, {
            STIFFNESS: params.elastic_layer_stiffness_n_per_m,
            DAMPING: params.elastic_layer_damping_n_s_per_m})
        refuse_unknown_parameters(self)
        params = params.with_elastic_layer(stiffness_n_per_m=live[STIFFNESS],
                                           damping_n_s_per_m=live[DAMPING])
        per_step = values['input_samples_per_step']
        if per_step not in (1, settings.substeps):
            raise ConfigError(f'{NODE_NAME}: parameter input_samples_per_step: must be 1 or '
                              f'equal to substeps ({settings.substeps}), got {per_step}')
        self._simulator = VehicleSimulator(params=params, settings=settings,
                                           input_samples_per_step=per_step)
        self._target_params = params  # what the last accepted parameter change asked for
        self._ramp_s = values[RAMP]
        # compiled changes, from the executor thread to the stepping thread, in order
        self._plans: queue.SimpleQueue = queue.SimpleQueue()
        self._specs = {spec.name: spec for spec in SPECS + LIVE_SPECS}
        self._lockstep = values['pacing'] == 'lockstep'
        self._samples_per_step = per_step
        self._step_s = settings.output_step_s
        self._schedule = RealTimeSchedule(
            step_s=self._step_s, max_catch_up_s=values['max_catch_up_s'],
            max_catch_up_rate=values['max_catch_up_rate'], now=time.perf_counter,
            sleep=time.sleep)
        self._transients = TransientWatch(step_s=settings.output_step_s)
        try:
            flats = [wheel_flat_from_text(text, wheel_radius_m=params.wheel_radius_m,
                                          wheel_names=WHEEL_NAMES)
                     for text in values['wheel_flats']]
        except ParameterRangeError as exc:
            raise ConfigError(f'{NODE_NAME}: parameter wheel_flats: {exc}') from None
        self._follower = TrackFollower(self._simulator, trailing_distances_m(params),
                                       wheel_flats=flats)
        # tells this run's records from a restarted or a second simulator's (exact in a double)
        self._run_id = random.getrandbits(52)
        self._other_simulators = 0
        # the stream must come at the rate the model integrates its samples at
        rate_hz = per_step / settings.output_step_s
        self._monitor = StreamMonitor(rate_hz=rate_hz, max_bridge_samples=int(round(
            values['max_bridge_s'] * rate_hz)))
        self._queue: collections.deque = collections.deque(
            maxlen=None if self._lockstep else int(values['max_queue_s'] / self._step_s
                                                   * per_step))
        self._condition = threading.Condition()
        self._stop = threading.Event()
        self._counters = LoopCounters()
        self._make_publishers(values)
        self.create_subscription(Float64MultiArray, graph.relative(graph.IRREGULARITY_TOPIC),
                                 self._on_chunk,
                                 STREAM_QOS)
        numeric_forms = numeric_forms_of(self._specs)

        def before_set(parameters: list) -> list:
            # every request passes here; rclpy's own checks (type, range, read-only) may
            # refuse it before the on-set callback, so refusals are counted as requests that
            # did not reach the post-set callback
            self._counters.parameter_requests += 1
            return numeric_forms(parameters)

        self.add_pre_set_parameters_callback(before_set)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self.create_timer(values['status_period_s'], quiet_at_shutdown(self, self._publish_status),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        ReadinessReporter(self)
        self._make_flow_control()
        self._gate = ReadinessGate(self, self._record_publishers, values['wait_for_nodes'])
        self._thread = threading.Thread(target=self._loop, name='stepper', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'{config.source.name}: preset {values["vehicle_preset"] or config.default_preset} '
            f'on track support {values["track_support"] or config.default_track_support}, '
            f'Ks3 {params.elastic_layer_stiffness_n_per_m:g} N/m, '
            f'{settings.contact_model.value} contact, {settings.integrator.value}, '
            f'{settings.substeps} sub-step(s), '
            f'{values["pacing"]} pacing')

    def _make_publishers(self, values: dict) -> None:
        self._step_publisher = stream_publisher(self, Float64MultiArray,
                                                graph.relative(graph.STEP_TOPIC))
        # the field names, once: the records carry only the layout's id
        self._layout_publisher = self.create_publisher(
            String, graph.relative(graph.STEP_LAYOUT_TOPIC), LATCHED_QOS)
        self._layout_publisher.publish(String(data=LAYOUT_JSON))
        # every output is published as CDR bytes serialized once (nodes/serialized.py): the
        # record is written straight into its message's bytes
        self._step_message, self._record = step_record_message()
        # the step records go out one per message while the topic has a subscriber (the
        # recorder takes them in batches; _recheck_subscribers)
        self._step_subscribed = True
        self._step_ns = int(round(self._step_s * 1e9))
        # stamp = step index x step + offset; ros_clock sets the offset when the schedule
        # (re)starts (_anchor_stamps), simulation leaves it 0
        self._stamp_offset_ns = 0
        self._anchor_stamps = values['stamp_source'] == 'ros_clock'
        self._stamp_on_ros_clock = self._anchor_stamps
        self._restamp_after_ns = int(values['max_catch_up_s'] * 1e9)
        self._stamp = Time()
        self._clock_message = ClockMessage(clock=self._stamp)
        self._batch_steps = values['batch_steps']
        self._batch_count = 0
        if self._batch_steps:
            self._batch_publisher = stream_publisher(self, Float64MultiArray,
                                                     graph.relative(graph.STEP_BATCH_TOPIC))
            self._batch = np.empty((self._batch_steps, FIELD_COUNT))
        self._status_publisher = self.create_publisher(
            String, graph.relative(graph.STATUS_TOPIC), 10)
        self._diagnostics = DiagnosticsPublisher(self)
        self._last_status: dict | None = None
        self._clock_publisher = (self.create_publisher(ClockMessage, graph.CLOCK_TOPIC,
                                                       CLOCK_QOS)
                                 if values['publish_clock'] else None)
        self._wheel_publishers = []
        self._typed_topics: list[str] = []      # resolved, for the recorders' progress
        self._first_stamp_ns: int | None = None
        # per wheel: hub acceleration subscribed, contact force subscribed
        # (_recheck_subscribers)
        self._typed_subscribed: list[tuple[bool, bool]] = []
        # the step records, one per message and in batches: a recorder takes one or the other
        self._record_publishers = [self._step_publisher] + (
            [self._batch_publisher] if self._batch_steps else [])
        self._output_publishers = list(self._record_publishers)
        if values['publish_per_wheel']:
            for wheel in WHEEL_NAMES:
                accel = AccelStamped()
                accel.header.frame_id = wheel
                force = WrenchStamped()
                force.header.frame_id = wheel
                self._wheel_publishers.append((
                    stream_publisher(self, AccelStamped,
                                     graph.relative(graph.hub_acceleration_topic(wheel))),
                    SerializedMessage(accel, [*STAMP_FIELDS, 'accel.linear.z']),
                    stream_publisher(self, WrenchStamped,
                                     graph.relative(graph.contact_force_topic(wheel))),
                    SerializedMessage(force, [*STAMP_FIELDS, 'wrench.force.z'])))
                self._output_publishers += [self._wheel_publishers[-1][0],
                                            self._wheel_publishers[-1][2]]
                self._typed_topics += [self._wheel_publishers[-1][0].topic_name,
                                       self._wheel_publishers[-1][2].topic_name]

    def _make_flow_control(self) -> None:
        # railvib_ros.protocol.flow: report the stream samples taken (the generator paces to them);
        # in lock-step wait for the recorders of our records
        self._progress_publisher = self.create_publisher(String, graph.PROGRESS_TOPIC, 10)
        self._reported: tuple[str, int] | None = None
        self._reported_at = 0.0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(REPORT_PERIOD_S, quiet_at_shutdown(self, self._report_progress),
                          clock=steady)
        self._progress = ProgressListener(self) if self._lockstep else None

    def _report_progress(self) -> None:
        next_index = self._monitor.next_index
        if next_index is None:
            return
        consumed = (self._monitor.stream_id, next_index - len(self._queue) - 1)
        now = time.monotonic()
        if consumed != self._reported or now - self._reported_at > REPEAT_S:
            self._progress_publisher.publish(String(data=simulator_report(
                self.get_fully_qualified_name(), *consumed)))
            self._reported, self._reported_at = consumed, now

    def _wait_for_recorders(self) -> None:
        """Lock-step: hold the next step while a recorder that reports receiving our records
        or per-wheel messages is more than OUTPUT_WINDOW_STEPS behind on any of them (so no
        queue overflows)."""
        topic = self._step_publisher.topic_name
        assert self._progress is not None  # lock-step listens to the recorders
        book = self._progress.book
        while not self._stop.is_set():
            now = time.monotonic()
            received = book.received(topic, self._run_id, now)
            behind = 0 if received is None else self._counters.steps - received
            if self._first_stamp_ns is not None:
                # a per-wheel message's stamp tells its step (stamps are 1 ms apart in
                # lock-step); stamps before this run's first are another run's
                latest_ns = self._stamp_offset_ns + self._counters.steps * self._step_ns
                for typed in self._typed_topics:
                    stamp_ns = book.stamp(typed, self._first_stamp_ns, now)
                    if stamp_ns is not None:
                        behind = max(behind, (latest_ns - stamp_ns) // self._step_ns)
            if behind <= OUTPUT_WINDOW_STEPS:
                return
            self._progress.wait(0.01)

    # -- input ---------------------------------------------------------------------------

    def _on_chunk(self, message: Float64MultiArray) -> None:
        checked = self._monitor.check([d.label for d in message.layout.dim],
                                      [d.size for d in message.layout.dim],
                                      np.frombuffer(message.data, dtype=float)
                                      if isinstance(message.data, array.array)
                                      else np.asarray(message.data, dtype=float))
        if checked.samples is None:
            throttled_warning(self, f'dropped {checked.verdict.value} irregularity chunk: '
                              f'{checked.reason}')
            return
        if checked.verdict is not Verdict.ACCEPTED:
            throttled_warning(self, f'irregularity stream {checked.verdict.value}: '
                              f'{checked.reason or "handled"}')
        with self._condition:
            if checked.new_segment:
                # the old segment's last samples that do not fill an output step are dropped,
                # so that the new one begins with a step
                for _ in range(len(self._queue) % self._samples_per_step):
                    self._queue.pop()
                    self._counters.dropped_samples += 1
            if self._queue.maxlen is not None:
                overflow = len(self._queue) + len(checked.samples) - self._queue.maxlen
                self._counters.dropped_samples += max(overflow, 0)
            rows = np.hstack([checked.samples, np.zeros((len(checked.samples), 2))])
            rows[0, 4] = float(checked.new_segment)
            rows[-1, 5] = float(checked.ends_stream)
            self._queue.extend(rows.tolist())  # plain lists unpack fastest
            self._condition.notify()

    def _on_set_parameters(self, parameters) -> object:
        return check_parameter_changes(self, self._specs, parameters)

    def _after_set_parameters(self, parameters) -> None:
        self._counters.parameter_changes += 1
        values = {p.name: p.value for p in parameters}
        self._ramp_s = values.get(RAMP, self._ramp_s)
        if STIFFNESS in values or DAMPING in values:
            # compile here, on the executor thread: the stepping thread only applies it
            target = self._target_params = self._target_params.with_elastic_layer(
                stiffness_n_per_m=values.get(STIFFNESS), damping_n_s_per_m=values.get(DAMPING))
            self._plans.put((self._simulator.plan_elastic_layer(
                stiffness_n_per_m=target.elastic_layer_stiffness_n_per_m,
                damping_n_s_per_m=target.elastic_layer_damping_n_s_per_m, ramp_s=self._ramp_s),
                self._ramp_s))

    # -- stepping ------------------------------------------------------------------------

    def close(self) -> None:
        """Stop the stepping thread and wait for it (run_node calls this at shutdown)."""
        self._stop.set()
        with self._condition:
            self._condition.notify_all()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        log_at_exit(self, f'final status: {json.dumps(self.status())}')

    def _take_samples(self, *, wait: bool, max_steps: int = 1) -> list | None:
        """Up to ``max_steps`` output steps' samples from the queue (a list per step), at
        least one, the first of a new segment only first; None if there are none."""
        per_step = self._samples_per_step
        with self._condition:
            if wait:
                while len(self._queue) < per_step and not self._stop.is_set():
                    self._condition.wait(timeout=0.1)
            steps: list = []
            # a new segment only first, the stream's end only last
            while len(steps) < max_steps and len(self._queue) >= per_step and not (
                    steps and (self._queue[0][4] or steps[-1][-1][5])):
                steps.append([self._queue.popleft() for _ in range(per_step)])
            return steps or None

    def _outputs_matched(self) -> bool:
        """True when every subscription the graph knows of is matched to our publishers."""
        return all(publisher.get_subscription_count()
                   >= self.count_subscribers(publisher.topic_name)
                   for publisher in self._output_publishers)

    def _loop(self) -> None:
        run_until_shutdown(self, self._run_steps)

    def _run_steps(self) -> None:
        counters = self._counters
        # model time starts with the stream: wait for its first sample, for the nodes of
        # wait_for_nodes to be matched with the step output both ways (the samples queue up
        # meanwhile), then briefly for any other discovered subscriber, so none misses step 1
        with self._condition:
            while not self._queue and not self._stop.is_set():
                self._condition.wait(timeout=0.1)
        waited = time.monotonic()
        while (missing := self._gate.missing()) and not self._stop.wait(0.01):
            if time.monotonic() - waited > WAIT_REPORT_S:
                throttled_warning(self, f'waiting for: {"; ".join(missing)}', period_s=5.0)
        settle_until = time.monotonic() + MATCH_TIMEOUT_S
        while not self._outputs_matched() and time.monotonic() < settle_until:
            self._stop.wait(0.01)
        schedule = self._schedule
        schedule.restart()
        while not self._stop.is_set():
            waited = False
            if self._lockstep:
                self._wait_for_recorders()
                self._flush_batch_before_waiting()
                samples = self._take_samples(wait=True, max_steps=LOCKSTEP_BATCH_STEPS)
            else:
                if schedule.wait_for_next():  # deadlines skipped: the stamps may jump
                    self._anchor_stamps = self._stamp_on_ros_clock
                samples = self._take_samples(wait=False)
                if samples is None:
                    # starved: model time waits for the track (no step on invented rail),
                    # then the real-time schedule restarts from the moment input is back
                    counters.waiting_since = time.perf_counter()
                    self._flush_batch_before_waiting()
                    samples = self._take_samples(wait=True)
                    if samples is not None:  # the input came back: that was a starvation
                        counters.starvations += 1
                        counters.starved_s += time.perf_counter() - counters.waiting_since
                    counters.waiting_since = None
                    schedule.restart()
                    self._anchor_stamps = self._stamp_on_ros_clock
                    waited = True
                schedule.stepped()
            if samples is None:
                continue  # stopping
            self._step(samples, waited=waited)

    def _step(self, steps_samples: list, *, waited: bool) -> None:
        while not self._plans.empty():
            plan, ramp_s = self._plans.get()
            self._simulator.apply(plan)
            self._transients.change(ramp_s)
            self._counters.stiffness_changes += 1
        # a sample row: position, left, right, bridged flag, begins-a-segment flag, ends-the-
        # stream flag (stream.py); a segment begins with an output step (_on_chunk aligns it)
        steps = self._follower.push_steps(
            steps_samples, new_segment=bool(steps_samples[0][0][4]), starved=waited)
        if steps_samples[-1][-1][5]:  # the last steps on the rail continued past the end
            steps += self._follower.finish_segment()
        for step in steps:
            self._counters.steps += 1
            self._publish(step)

    def _publish(self, step: FollowedStep) -> None:
        result = step.result
        simulator = self._simulator
        params = simulator.params
        encode_record(result, step_index=step.step_index,
                      stiffness_n_per_m=params.elastic_layer_stiffness_n_per_m,
                      damping_n_s_per_m=params.elastic_layer_damping_n_s_per_m,
                      starved=step.starved, out=self._record, segment=step.segment,
                      bridged=step.bridged, run_id=self._run_id)
        if step.step_index % TYPED_RECHECK_STEPS == 1:
            self._recheck_subscribers()
        if self._step_subscribed:
            # the record array is the message's data buffer (filled in place above)
            self._step_publisher.publish(self._step_message.serialized())
        if self._batch_steps:
            self._batch[self._batch_count] = self._record
            self._batch_count += 1
            if self._batch_count == self._batch_steps:
                self._publish_batch()
        transient = self._transients.observe(result.hub_acceleration_m_per_s2)
        if transient is not None:
            self._counters.change_transients += 1
            self.get_logger().warning(
                f'the live elastic-layer change to Ks3 {params.elastic_layer_stiffness_n_per_m:g} '
                f'N/m gave a transient: peak hub acceleration {transient.peak_m_per_s2:.4g} '
                f'm/s², {transient.ratio:.3g} x the {transient.reference_m_per_s2:.4g} m/s² '
                f'before it; a longer {RAMP} (now {self._ramp_s:g} s) makes it smaller')
        if self._anchor_stamps:
            # the schedule (re)started: stamps that fell behind the node's clock by more than
            # max_catch_up_s (at the first step: by the whole wall time) jump to it; a short
            # wait keeps them 1 ms apart. They never go back (0 with use_sim_time before any
            # /clock: simulation time)
            self._anchor_stamps = False
            behind_ns = (self.get_clock().now().nanoseconds - step.step_index * self._step_ns
                         - self._stamp_offset_ns)
            if behind_ns > self._restamp_after_ns:
                self._stamp_offset_ns += behind_ns
        # every stamped message holds this one Time object: set it once per step
        stamp_ns = self._stamp_offset_ns + step.step_index * self._step_ns
        if self._first_stamp_ns is None:
            self._first_stamp_ns = stamp_ns
        self._stamp.sec, self._stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        if self._wheel_publishers:
            self._publish_typed(step)
        if self._clock_publisher is not None:
            self._clock_publisher.publish(self._clock_message)

    def _publish_batch(self) -> None:
        """Send the records batched so far (a full batch, or what there is before a wait)."""
        count, self._batch_count = self._batch_count, 0
        message = Float64MultiArray()
        message.layout.dim = [
            MultiArrayDimension(label=BATCH_LABEL, size=count, stride=count * FIELD_COUNT),
            MultiArrayDimension(label=LAYOUT_LABEL, size=FIELD_COUNT, stride=FIELD_COUNT)]
        message.data = array.array('d', self._batch[:count].tobytes())
        self._batch_publisher.publish(message)

    def _flush_batch_before_waiting(self) -> None:
        # a partial batch goes out before the loop waits for input, not after it
        if self._batch_count and len(self._queue) < self._samples_per_step:
            self._publish_batch()

    def _recheck_subscribers(self) -> None:
        # a publish nobody takes costs more than the model step (16 of them per step): the
        # per-step outputs go only to topics with subscribers, looked at every
        # TYPED_RECHECK_STEPS steps (a new subscriber gets its first message within as many)
        self._step_subscribed = self._step_publisher.get_subscription_count() > 0
        self._typed_subscribed = [
            (accel_pub.get_subscription_count() > 0, force_pub.get_subscription_count() > 0)
            for accel_pub, _, force_pub, _ in self._wheel_publishers]

    def _publish_typed(self, step: FollowedStep) -> None:
        if not any(accel or force for accel, force in self._typed_subscribed):
            return
        accel = step.result.hub_acceleration_m_per_s2.tolist()
        force = step.result.contact_force_n.tolist()
        sec, nanosec = self._stamp.sec, self._stamp.nanosec
        for index, ((accel_pub, accel_msg, force_pub, force_msg), (to_accel, to_force)) in \
                enumerate(zip(self._wheel_publishers, self._typed_subscribed)):
            if to_accel:
                accel_msg.set(sec, nanosec, accel[index])
                accel_pub.publish(accel_msg.serialized())
                self._counters.typed_messages += 1
            if to_force:
                force_msg.set(sec, nanosec, force[index])
                force_pub.publish(force_msg.serialized())
                self._counters.typed_messages += 1

    def status(self) -> dict:
        """Counters of the loop and of the stream monitor, as a JSON-able dict."""
        counters = self._counters
        schedule = self._schedule.counters
        lateness = np.array(tuple(schedule.lateness_s) or (0.0,))
        return {
            'steps': counters.steps, 'sim_time_s': self._simulator.time_s,
            'starvations': counters.starvations, 'starved_s': counters.starved_s,
            'waiting_for_input': counters.waiting_since is not None,
            'overruns': schedule.overruns,
            'skipped_steps': schedule.skipped_steps, 'dropped_samples': counters.dropped_samples,
            'stiffness_changes': counters.stiffness_changes,
            'change_transients': counters.change_transients,
            'typed_messages': counters.typed_messages,
            'refused_parameters': counters.parameter_requests - counters.parameter_changes,
            'elastic_layer_stiffness_n_per_m':
                self._simulator.params.elastic_layer_stiffness_n_per_m,
            'lateness_p50_s': float(np.percentile(lateness, 50)),
            'lateness_p99_s': float(np.percentile(lateness, 99)),
            'lateness_max_s': schedule.max_lateness_s,
            'chunks': dict(self._monitor.counters.chunks),
            'missing_samples': self._monitor.counters.missing_samples,
            'bridged_samples': self._monitor.counters.bridged_samples,
            'segments': self._follower.segment + 1,
            'other_simulators': self._other_simulators,
            'queued_samples': len(self._queue),
        }

    def _publish_status(self) -> None:
        # another publisher of step records in this domain: a second simulator (counted
        # here, on the executor thread, while the node's context is valid)
        self._other_simulators = max(
            self.count_publishers(self._step_publisher.topic_name) - 1, 0)
        status = self.status()
        if status['other_simulators']:
            throttled_warning(self, f'{status["other_simulators"]} other publisher(s) of '
                              f'{self._step_publisher.topic_name} in this domain: their records '
                              'mix with ours (run_id tells them apart)')
        self._status_publisher.publish(String(data=json.dumps(status)))
        self._diagnostics.publish(simulator_health(status, self._last_status))
        self._last_status = status


def main() -> int:
    """Entry point of the ``vehicle_simulator`` executable."""
    return run_node(VehicleSimulatorNode)


if __name__ == '__main__':
    raise SystemExit(main())
