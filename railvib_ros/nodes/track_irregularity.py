"""``track_irregularity``: streams the synthesised left/right rail profile in chunks.

The profile comes from a preset of ``config/track.yaml``, with the node's parameters
overriding its seed, speed, sample rate, band and scaling. Chunks follow the layout of
:mod:`railvib_ros.protocol.stream`; they are published at most ``lead_s`` of track ahead of the
slowest simulator that reports consuming them (:mod:`railvib_ros.protocol.flow`), and, unless
``rate_scale`` is 0, no faster than ``rate_scale`` times real time (``lead_s`` ahead of that
wall-clock schedule): a real-time consumer never waits, a lock-step one gets the stream as
fast as it takes it and none is ever flooded. At ``rate_scale`` 0 the chunks have
``unpaced_chunk_samples`` samples (per-message costs would bound such a run).
Streaming starts when every node of ``wait_for_nodes`` is ready (:mod:`railvib_ros.protocol.\
readiness`): its subscription matched with this publisher both ways, and its own outputs matched
with every other waited-for node that subscribes to them; until then it logs what it waits for.
"""
from __future__ import annotations

import array
import threading
import time
import uuid

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from railvib_ros.protocol import graph
from railvib_ros.protocol.health import generator_health
from railvib_ros.nodes.common import (
    fail_node, ProgressListener, quiet_at_shutdown, RefusedPublishes, run_node, run_until_shutdown,
    stream_publisher, throttled_warning)
from railvib_ros.nodes.parameters import (
    declare_parameters, node_defaults, refuse_unknown_parameters)
from railvib_ros.nodes.specs import TRACK_OVERRIDE_SPECS, TRACK_SPECS
from railvib_ros.nodes.diagnostics import DiagnosticsPublisher
from railvib_ros.nodes.readiness import ReadinessGate
from railvib_ros.protocol.stream import chunk_layout, SAMPLE_FIELD_COUNT
from railvib_ros.runtime.generator import GeneratorRuntime, synthesizer_from_parameters
from railvib_ros.track.plausibility import load_rail_bounds
from railvib_ros.track.presets import load_track_config

__all__ = ['DIAGNOSTICS_PERIOD_S', 'main', 'TrackIrregularityNode']

NODE_NAME = graph.TRACK_NODE
DIAGNOSTICS_PERIOD_S = 1.0


class TrackIrregularityNode(Node):
    """ROS adapter of the rail profile synthesizer (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        values = declare_parameters(self, TRACK_SPECS, node_defaults(NODE_NAME))
        config = load_track_config(values['track_config_file'] or None)
        preset = config.preset(values['track_preset'] or None)
        overrides = declare_parameters(self, TRACK_OVERRIDE_SPECS, {
            'seed': preset.seed, 'speed_m_per_s': preset.speed_m_per_s,
            'sample_rate_hz': preset.sample_rate_hz, 'band_wavelength_m': '',
            'scaling': preset.scaling.value,
            'scaling_target_m': preset.scaling_target_m or 0.0})
        refuse_unknown_parameters(self)
        preset, synthesizer, caught = synthesizer_from_parameters(preset, values, overrides)
        for warning in caught:
            self.get_logger().warning(str(warning.message))
        rate_hz = preset.sample_rate_hz
        chunk = values['unpaced_chunk_samples' if values['rate_scale'] == 0 else 'chunk_samples']
        self._publisher = stream_publisher(self, Float64MultiArray,
                                           graph.relative(graph.IRREGULARITY_TOPIC))
        self._refused = RefusedPublishes(self)
        self._gate = ReadinessGate(self, [self._publisher], values['wait_for_nodes'] or ())
        self._progress = ProgressListener(self)  # the consumers' progress (protocol.flow)
        self.runtime = GeneratorRuntime(
            stream=synthesizer.stream(start_m=values['start_position_m']),
            stream_id=uuid.uuid4().hex[:12], rate_hz=rate_hz, rate_scale=values['rate_scale'],
            chunk_samples=chunk, lead_samples=int(values['lead_s'] * rate_hz),
            total_samples=(int(round(values['duration_s'] * rate_hz))
                           if values['duration_s'] > 0 else None),
            progress=self._progress.book, ports=self, rail_bounds=load_rail_bounds())
        self._message = Float64MultiArray()
        self._message.layout.dim = self._layout(chunk)
        self._diagnostics = DiagnosticsPublisher(self)
        self.create_timer(DIAGNOSTICS_PERIOD_S, quiet_at_shutdown(self, self._publish_diagnostics),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._thread = threading.Thread(target=run_until_shutdown, args=(self, self._stream),
                                        name='streamer', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'{config.source.name}: preset {preset.name}, seed {preset.seed}, '
            f'{preset.speed_m_per_s:g} m/s, {rate_hz:g} Hz, rail RMS '
            f'{synthesizer.rail_rms_m * 1e3:.4g} mm, {chunk} samples per message')

    # -- ports of the runtime (railvib_ros.runtime.generator.GeneratorPorts) ---------------

    def missing_peers(self) -> list[str]:
        return self._gate.missing()

    def publish_chunk(self, data: np.ndarray, *, last: bool) -> None:
        if last:  # the last chunk ends exactly at duration_s and says so
            self._message.layout.dim = self._layout(len(data) // SAMPLE_FIELD_COUNT, last=True)
        self._message.data = array.array('d', data.tobytes())
        try:
            self._publisher.publish(self._message)
        except RuntimeError as error:  # rcl's RCLError: the simulator sees a gap
            self._refused.add(error, f'a chunk of {len(data) // SAMPLE_FIELD_COUNT} samples')

    def wait_for_progress(self, timeout_s: float) -> None:
        self._progress.wait(timeout_s)

    def warn(self, message: str, *, key: str | None = None, period_s: float = 1.0) -> None:
        throttled_warning(self, message, period_s=period_s)

    def fail(self, message: str) -> None:
        fail_node(self, message)

    # -- the node --------------------------------------------------------------------------

    def _layout(self, count: int, *, last: bool = False) -> list[MultiArrayDimension]:
        # a new identity per run, so a consumer tells a restart from a stray chunk
        return [MultiArrayDimension(label=label, size=size, stride=stride)
                for label, size, stride in chunk_layout(count, stream_id=self.runtime.stream_id,
                                                        rate_hz=self.runtime.rate_hz,
                                                        ends_stream=last)]

    def _stream(self) -> None:
        runtime = self.runtime
        if runtime.wait_to_start() and self._gate.waited_for:
            self.get_logger().info(f'{", ".join(self._gate.waited_for)} ready: streaming')
        runtime.run()

    def _publish_diagnostics(self) -> None:
        runtime = self.runtime
        self._diagnostics.publish(generator_health(
            missing=runtime.missing, waited_s=time.monotonic() - runtime.wait_began_s,
            samples=runtime.stream.next_index, ended=runtime.ended,
            refused_publishes=self._refused.count))

    def close(self) -> None:
        """Stop the streaming thread and wait for it (run_node calls this at shutdown)."""
        self.runtime.stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)


def main() -> int:
    """Entry point of the ``track_irregularity`` executable."""
    return run_node(TrackIrregularityNode)


if __name__ == '__main__':
    raise SystemExit(main())
