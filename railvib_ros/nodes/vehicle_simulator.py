"""``vehicle_simulator``: the 25-DOF model stepped at 1 kHz on the irregularity stream.

The ROS adapter of :class:`railvib_ros.runtime.simulator.SimulatorRuntime` (input path,
pacing, stamps, records: see there): it declares the parameters (:mod:`railvib_ros.nodes.specs`,
defaults in ``config/nodes.yaml``), subscribes to the irregularity stream, runs the runtime on a
stepping thread and publishes per step the aggregated step record (while the step topic has a
subscriber), the records in batches on the step-batch topic, and (optionally) one AccelStamped
per hub and one WrenchStamped per contact while subscribed; ``/clock`` carries the step times.
``elastic_layer_stiffness_n_per_m``, ``elastic_layer_damping_n_s_per_m`` and
``stiffness_ramp_s`` change live.
"""
from __future__ import annotations

import array
import json
import threading
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String

from railvib_ros.model.follower import FollowedStep
from railvib_ros.nodes.common import (
    log_at_exit, ProgressListener, quiet_at_shutdown, RefusedPublishes, run_node,
    run_until_shutdown, STREAM_QOS, Throttle)
from railvib_ros.nodes.diagnostics import DiagnosticsPublisher
from railvib_ros.nodes.parameters import (
    check_parameter_changes, declare_parameters, node_defaults, numeric_forms_of,
    refuse_unknown_parameters)
from railvib_ros.nodes.readiness import ReadinessGate, ReadinessReporter
from railvib_ros.nodes.specs import live_specs_of, SIMULATOR_SPECS
from railvib_ros.nodes.step_outputs import StepPublishers
from railvib_ros.protocol import graph
from railvib_ros.protocol.flow import (
    REALTIME_REPORT_PERIOD_S, REPEAT_S, REPORT_PERIOD_S, simulator_report)
from railvib_ros.protocol.health import simulator_health
from railvib_ros.protocol.stream import Verdict
from railvib_ros.runtime.simulator import build_runtime, load_model

__all__ = ['main', 'VehicleSimulatorNode']

STIFFNESS, DAMPING, RAMP = (graph.STIFFNESS_PARAMETER, graph.DAMPING_PARAMETER,
                            graph.RAMP_PARAMETER)


class VehicleSimulatorNode(Node):
    """ROS adapter of the vehicle simulator's runtime (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(graph.SIMULATOR_NODE)
        values = declare_parameters(self, SIMULATOR_SPECS, node_defaults(graph.SIMULATOR_NODE))
        config, params, settings = load_model(values)
        live_specs = live_specs_of(params)
        live = declare_parameters(self, live_specs, {
            STIFFNESS: params.elastic_layer_stiffness_n_per_m,
            DAMPING: params.elastic_layer_damping_n_s_per_m})
        refuse_unknown_parameters(self)
        params = params.with_elastic_layer(stiffness_n_per_m=live[STIFFNESS],
                                           damping_n_s_per_m=live[DAMPING])
        self._throttle = Throttle(logger=self.get_logger())
        self._counts = {'parameter_requests': 0, 'parameter_changes': 0, 'other_simulators': 0,
                        'other_generators': 0}
        self._outputs = StepPublishers(self, values)
        self._refused = RefusedPublishes(self)
        self._status_publisher = self.create_publisher(
            String, graph.relative(graph.STATUS_TOPIC), 10)
        self._diagnostics = DiagnosticsPublisher(self)
        self._last_status: dict | None = None
        self._record_readers = 0   # subscribers of the step records at the last status
        lockstep = values['pacing'] == 'lockstep'
        self._progress = ProgressListener(self) if lockstep else None
        self.runtime = build_runtime(
            values, params, settings, ports=self,
            record_topic=self._outputs.step_publisher.topic_name,
            typed_topics=self._outputs.typed_topics,
            progress=self._progress.book if self._progress else None,
            wait_for_progress=self._progress.wait if self._progress else time.sleep)
        self.create_subscription(Float64MultiArray, graph.relative(graph.IRREGULARITY_TOPIC),
                                 self._on_chunk, STREAM_QOS)
        specs = {spec.name: spec for spec in SIMULATOR_SPECS + live_specs}
        numeric_forms = numeric_forms_of(specs)

        def before_set(parameters: list) -> list:
            # every request passes here; rclpy's own checks (type, range, read-only) may
            # refuse it before the on-set callback, so refusals are counted as requests that
            # did not reach the post-set callback
            self._counts['parameter_requests'] += 1
            return numeric_forms(parameters)

        self.add_pre_set_parameters_callback(before_set)
        self.add_on_set_parameters_callback(
            lambda parameters: check_parameter_changes(self, specs, parameters))
        self.add_post_set_parameters_callback(self._after_set_parameters)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(values['status_period_s'], quiet_at_shutdown(self, self._publish_status),
                          clock=steady)
        # railvib_ros.protocol.flow: report the stream samples taken (the generator paces to
        # them)
        self._progress_publisher = self.create_publisher(String, graph.PROGRESS_TOPIC, 10)
        self._reported: tuple[str, int] | None = None
        self._reported_at_s = 0.0
        self.create_timer(REPORT_PERIOD_S if lockstep else REALTIME_REPORT_PERIOD_S,
                          quiet_at_shutdown(self, self._report_progress), clock=steady)
        ReadinessReporter(self)
        self._gate = ReadinessGate(self, self._outputs.record_publishers, values['wait_for_nodes'])
        self._thread = threading.Thread(target=run_until_shutdown, args=(self, self.runtime.run),
                                        name='stepper', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'{config.source.name}: preset {values["vehicle_preset"] or config.default_preset} '
            f'on track support {values["track_support"] or config.default_track_support}, '
            f'Ks3 {params.elastic_layer_stiffness_n_per_m:g} N/m, '
            f'{settings.contact_model.value} contact, {settings.integrator.value}, '
            f'{settings.substeps} sub-step(s), {values["pacing"]} pacing')

    # -- ports of the runtime (railvib_ros.runtime.simulator.SimulatorPorts) ---------------

    def missing_peers(self) -> list[str]:
        return self._gate.missing()

    def outputs_matched(self) -> bool:
        return all(publisher.get_subscription_count()
                   >= self.count_subscribers(publisher.topic_name)
                   for publisher in self._outputs.output_publishers)

    def per_step_subscribed(self) -> bool:
        return self._outputs.per_step_subscribed

    def waiting(self) -> None:
        try:
            self._outputs.repeat_clock()
        except RuntimeError as error:  # rcl's RCLError
            self._refused.add(error, 'a repeated /clock')

    def ros_now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def publish_step(self, step: FollowedStep, record: np.ndarray, stamp_ns: int) -> None:
        try:
            self._outputs.publish_step(step, record, stamp_ns)
        except RuntimeError as error:  # rcl's RCLError
            self._refused.add(error, f'step {step.step_index}')

    def publish_batch(self, records: np.ndarray) -> None:
        try:
            self._outputs.publish_batch(records)
        except RuntimeError as error:  # rcl's RCLError
            self._refused.add(error, f'a batch of {len(records)} records')

    def warn(self, message: str, *, key: str | None = None, period_s: float = 1.0) -> None:
        if key is None:
            self.get_logger().warning(message)
        else:
            self._throttle.warning(key, message, period_s=period_s)

    # -- executor callbacks ----------------------------------------------------------------

    def _on_chunk(self, message: Float64MultiArray) -> None:
        checked = self.runtime.put_chunk(
            [d.label for d in message.layout.dim], [d.size for d in message.layout.dim],
            np.frombuffer(message.data, dtype=float) if isinstance(message.data, array.array)
            else np.asarray(message.data, dtype=float))
        if checked.samples is None:
            self.warn(f'dropped {checked.verdict.value} irregularity chunk: {checked.reason}',
                      key='dropped')
        elif checked.verdict is not Verdict.ACCEPTED:
            self.warn(f'irregularity stream {checked.verdict.value}: '
                      f'{checked.reason or "handled"}', key='handled')

    def _after_set_parameters(self, parameters) -> None:
        self._counts['parameter_changes'] += 1
        values = {p.name: p.value for p in parameters}
        self.runtime.ramp_s = values.get(RAMP, self.runtime.ramp_s)
        if STIFFNESS in values or DAMPING in values:
            # compiled here, on the executor thread: the stepping thread only applies it
            ramp_s = self.runtime.change_elastic_layer(
                stiffness_n_per_m=values.get(STIFFNESS), damping_n_s_per_m=values.get(DAMPING))
            if ramp_s > self.runtime.ramp_s:
                per_decade_s = self.runtime.simulator.settings.elastic_layer_ramp_s_per_decade
                self.get_logger().info(
                    f'elastic layer: Ks3 {self.runtime.target.elastic_layer_stiffness_n_per_m:g} '
                    f'N/m ramped over {ramp_s:.3g} s, not {self.runtime.ramp_s:g} s: a live '
                    f'change takes at least {per_decade_s:g} s per decade (vehicle.yaml)')

    def _report_progress(self) -> None:
        consumed = self.runtime.inputs.consumed_index()
        if consumed is None:
            return
        report = (self.runtime.inputs.monitor.stream_id, consumed)
        now_s = time.monotonic()
        if report != self._reported or now_s - self._reported_at_s > REPEAT_S:
            self._progress_publisher.publish(String(data=simulator_report(
                self.get_fully_qualified_name(), *report)))
            self._reported, self._reported_at_s = report, now_s

    def status(self) -> dict:
        """The runtime's counters and the node's, as a JSON-able dict."""
        counts = self._counts
        return {**self.runtime.status(), 'typed_messages': self._outputs.typed_messages,
                'refused_parameters': counts['parameter_requests'] - counts['parameter_changes'],
                'other_simulators': counts['other_simulators'],
                'other_generators': counts['other_generators'],
                'refused_publishes': self._refused.count}

    def _publish_status(self) -> None:
        # another publisher of step records in this domain: a second simulator (counted
        # here, on the executor thread, while the node's context is valid)
        topic = self._outputs.step_publisher.topic_name
        others = self._counts['other_simulators'] = max(self.count_publishers(topic) - 1, 0)
        if others:
            self.warn(f'{others} other publisher(s) of {topic} in this domain: their records mix '
                      'with ours (run_id tells them apart)', key='others')
        # a second generator on our stream: each new stream id begins a new segment and the
        # chunks of the one before are dropped as stale (the newest stream is followed)
        stream = self.resolve_topic_name(graph.relative(graph.IRREGULARITY_TOPIC))
        generators = self._counts['other_generators'] = max(
            self.count_publishers(stream) - 1, 0)
        if generators:
            self.warn(f'{generators} other publisher(s) of {stream}: each new stream begins a '
                      'new segment and the one before is dropped', key='generators')
        # a recorder that went away (killed, its disk full): the records go nowhere now
        readers = sum(publisher.get_subscription_count()
                      for publisher in self._outputs.record_publishers)
        if self._record_readers and not readers:
            self.warn(f'the step records lost their last subscriber ({topic} and its batches): '
                      'a recorder ended?', key='readers', period_s=10.0)
        self._record_readers = readers
        status = self.status()
        self._status_publisher.publish(String(data=json.dumps(status)))
        self._diagnostics.publish(simulator_health(status, self._last_status))
        self._last_status = status

    def close(self) -> None:
        """Stop the stepping thread and wait for it (run_node calls this at shutdown)."""
        self.runtime.close()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        log_at_exit(self, f'final status: {json.dumps(self.status())}')


def main() -> int:
    """Entry point of the ``vehicle_simulator`` executable."""
    return run_node(VehicleSimulatorNode)


if __name__ == '__main__':
    raise SystemExit(main())
