"""``track_irregularity``: streams the synthesised left/right rail profile in chunks.

The profile comes from a preset of ``config/track.yaml``, with the node's parameters
overriding its seed, speed, sample rate, band and scaling. Chunks follow the layout of
:mod:`railvib_ros.protocol.stream`; they are published at most ``lead_s`` of track ahead of the
slowest simulator that reports consuming them (:mod:`railvib_ros.protocol.flow`), and, unless
``rate_scale`` is 0, no faster than ``rate_scale`` times real time (``lead_s`` ahead of that
wall-clock schedule): a real-time consumer never waits, a lock-step one gets the stream as
fast as it takes it and none is ever flooded. At ``rate_scale`` 0 the chunks have
``unpaced_chunk_samples`` samples (per-message costs would bound such a run).
Streaming starts when every node of ``wait_for_nodes`` is ready
(:mod:`railvib_ros.protocol.readiness`):
its subscription matched with this publisher both ways, and its own outputs matched with every
other waited-for node that subscribes to them; until then the node logs what it waits for.
"""
from __future__ import annotations

import array
import dataclasses
import threading
import time
import uuid
import warnings
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from railvib_ros.protocol import graph
from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.protocol.health import generator_health
from railvib_ros.nodes.common import (
    ProgressListener, quiet_at_shutdown, run_node, run_until_shutdown, stream_publisher,
    throttled_warning)
from railvib_ros.nodes.parameters import (
    declare_parameters, node_defaults, ParameterSpec, refuse_unknown_parameters)
from railvib_ros.nodes.diagnostics import DiagnosticsPublisher
from railvib_ros.nodes.readiness import ReadinessGate
from railvib_ros.protocol.stream import chunk_layout, encode_chunk
from railvib_ros.track.defects import defect_from_text
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer, ScalingMode

__all__ = ['DIAGNOSTICS_PERIOD_S', 'main', 'NODE_NAME', 'OVERRIDE_SPECS', 'SPECS',
           'TrackIrregularityNode', 'WAIT_REPORT_S']

NODE_NAME = graph.TRACK_NODE
WAIT_REPORT_S = 2.0
DIAGNOSTICS_PERIOD_S = 1.0
"""Waiting longer than this (s) for the nodes of ``wait_for_nodes`` is logged (every 5 s)."""
SPECS = (
    ParameterSpec('track_preset', str, 'track preset of track.yaml ("" = default)'),
    ParameterSpec('track_config_file', str, 'track YAML ("" = the package\'s own)'),
    ParameterSpec('chunk_samples', int, 'samples per message', low=1, high=10000),
    ParameterSpec('unpaced_chunk_samples', int, 'samples per message at rate_scale 0 (fewer, '
                  'larger messages for a run as fast as the consumers go)', low=1, high=10000),
    ParameterSpec('rate_scale', float, 'publish at most this many times faster than real '
                  'time; 0 = as fast as the consumers take it (flow control)',
                  low=0.0, high=1000.0),
    ParameterSpec('lead_s', float, 'publish this far ahead (s of track time)', low=0.0,
                  high=10.0),
    ParameterSpec('start_position_m', float, 'track position of the first sample (m); the '
                  'profile fades in from there', low=-1.0e9, high=1.0e9),
    ParameterSpec('duration_s', float, 'stop streaming after this much track time (s; 0 = '
                  'never)', low=0.0, high=1.0e9),
    ParameterSpec('wait_for_nodes', list, 'start streaming once these nodes are ready (matched '
                  'both ways, see railvib_ros.protocol.readiness); [] = at once'),
    ParameterSpec('defects', list, 'local rail defects added to the preset\'s, each "dipped_joint '
                  'position_m=… total_angle_rad=… length_m=…" or "dip position_m=… depth_m=… '
                  'length_m=…" [rail=left|right] (railvib_ros.track.defects)'),
)
# overrides of the preset: declared with the preset's own values as defaults
OVERRIDE_SPECS = (
    ParameterSpec('seed', int, 'random seed of the synthesis (same seed, same profile)',
                  low=0, high=2 ** 31 - 1),
    ParameterSpec('speed_m_per_s', float, 'vehicle speed (m/s)', low=0.1, high=150.0),
    ParameterSpec('sample_rate_hz', float, 'samples per second of track time (Hz)', low=1.0,
                  high=1.0e6),
    ParameterSpec('band_wavelength_m', str, 'synthesis band "shortest,longest" wavelength '
                  '(m); "" = the preset\'s band'),
    ParameterSpec('scaling', str, 'amplitude scaling', choices=('none', 'rms', 'peak')),
    ParameterSpec('scaling_target_m', float, 'target RMS or expected peak of each rail (m)',
                  low=0.0, high=0.1),
)


def _band_override(text: str) -> tuple[float, float] | None:
    """Parse ``"shortest,longest"`` (m); ``""`` means no override."""
    if not text:
        return None
    try:
        shortest, longest = (float(part) for part in text.split(','))
    except ValueError:
        raise ConfigError(f'{NODE_NAME}: parameter band_wavelength_m must be "shortest,longest" '
                          f'in m, got {text!r}') from None
    return shortest, longest


class TrackIrregularityNode(Node):
    """ROS adapter of the rail profile synthesizer (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        values = declare_parameters(self, SPECS, node_defaults(NODE_NAME))
        config = load_track_config(values['track_config_file'] or None)
        preset = config.preset(values['track_preset'] or None)
        overrides = declare_parameters(self, OVERRIDE_SPECS, {
            'seed': preset.seed, 'speed_m_per_s': preset.speed_m_per_s,
            'sample_rate_hz': preset.sample_rate_hz, 'band_wavelength_m': '',
            'scaling': preset.scaling.value,
            'scaling_target_m': preset.scaling_target_m or 0.0})
        refuse_unknown_parameters(self)
        band = _band_override(overrides['band_wavelength_m'])
        try:
            defects = preset.defects + tuple(defect_from_text(text)
                                             for text in values['defects'])
        except ParameterRangeError as error:
            raise ConfigError(f'{NODE_NAME}: parameter defects: {error}') from None
        band_change: dict[str, Any] = (
            {'band_wavelength_m': band, 'band_frequency_hz': None} if band else {})
        preset = dataclasses.replace(
            preset, seed=overrides['seed'], speed_m_per_s=overrides['speed_m_per_s'],
            sample_rate_hz=overrides['sample_rate_hz'], scaling=ScalingMode(overrides['scaling']),
            scaling_target_m=overrides['scaling_target_m'] or None, defects=defects,
            **band_change)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            try:
                synthesizer = RailProfileSynthesizer.from_preset(
                    preset, fade_in_start_m=values['start_position_m'])
            except ValueError as error:  # ParameterRangeError, BandError: a bad combination
                raise ConfigError(f'{NODE_NAME}: preset {preset.name} with the parameters in '
                                  f'effect: {error}') from None
        for warning in caught:
            self.get_logger().warning(str(warning.message))
        self._stream = synthesizer.stream(start_m=values['start_position_m'])
        self._rate_hz = preset.sample_rate_hz
        self._stream_id = uuid.uuid4().hex[:12]
        self._rate_scale = values['rate_scale']
        self._chunk = values['unpaced_chunk_samples' if self._rate_scale == 0 else
                             'chunk_samples']
        self._lead_samples = int(values['lead_s'] * self._rate_hz)
        self._total_samples = (int(round(values['duration_s'] * self._rate_hz))
                               if values['duration_s'] > 0 else None)
        self._publisher = stream_publisher(self, Float64MultiArray,
                                           graph.relative(graph.IRREGULARITY_TOPIC))
        self._gate = ReadinessGate(self, [self._publisher], values['wait_for_nodes'] or ())
        # the consumers' progress (railvib_ros.protocol.flow): never more than the lead ahead of
        # them
        self._progress = ProgressListener(self)
        self._window = max(self._lead_samples, 2 * self._chunk)
        self._sent_at = 0.0
        self._missing: list[str] = []
        self._wait_began = time.monotonic()
        self._ended = False
        self._diagnostics = DiagnosticsPublisher(self)
        self.create_timer(DIAGNOSTICS_PERIOD_S, quiet_at_shutdown(self, self._publish_diagnostics),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name='streamer', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'{config.source.name}: preset {preset.name}, seed {preset.seed}, '
            f'{preset.speed_m_per_s:g} m/s, {self._rate_hz:g} Hz, rail RMS '
            f'{synthesizer.rail_rms_m * 1e3:.4g} mm, {self._chunk} samples per message')

    def close(self) -> None:
        """Stop the streaming thread and wait for it (run_node calls this at shutdown)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def _layout(self, count: int, *, last: bool = False) -> list[MultiArrayDimension]:
        # a new identity per run, so a consumer tells a restart from a stray chunk
        return [MultiArrayDimension(label=label, size=size, stride=stride)
                for label, size, stride in chunk_layout(count, stream_id=self._stream_id,
                                                        rate_hz=self._rate_hz,
                                                        ends_stream=last)]

    def _loop(self) -> None:
        run_until_shutdown(self, self._stream_chunks)

    def _due(self, started: float) -> float:
        """The stream index up to which samples may go out now."""
        due = float('inf') if self._rate_scale == 0 else (
            (time.perf_counter() - started) * self._rate_hz * self._rate_scale
            + self._lead_samples)
        consumed = self._progress.book.consumed(self._stream_id, time.monotonic())
        if consumed is not None:
            due = min(due, consumed + 1 + self._window)
        elif self._rate_scale == 0:
            # nobody says how far they are (not yet, or the simulator was killed): the first
            # window, then a chunk per chunk of real time, so that a consumer that joins gets
            # the stream going again (it stalled here for good before)
            next_index = self._stream.next_index
            trickle = time.perf_counter() - self._sent_at >= self._chunk / self._rate_hz
            due = max(self._window, next_index + self._chunk if trickle else next_index)
        return due

    def _publish_diagnostics(self) -> None:
        self._diagnostics.publish(generator_health(
            missing=self._missing, waited_s=time.monotonic() - self._wait_began,
            samples=self._stream.next_index, ended=self._ended))

    def _stream_chunks(self) -> None:
        while (missing := self._gate.missing()) and not self._stop.wait(0.01):
            self._missing = missing
            if time.monotonic() - self._wait_began > WAIT_REPORT_S:
                throttled_warning(self, f'waiting for: {"; ".join(missing)}', period_s=5.0)
        self._missing = []
        if self._stop.is_set():
            return
        if self._gate.waited_for:
            self.get_logger().info(f'{", ".join(self._gate.waited_for)} ready: streaming')
        started = time.perf_counter()
        message = Float64MultiArray()
        message.layout.dim = self._layout(self._chunk)
        # a consumer's report, or half a chunk of the schedule, whichever comes first
        wait_s = self._chunk / self._rate_hz / self._rate_scale / 2 if self._rate_scale else 0.01
        while not self._stop.is_set():
            due = self._due(started)
            while self._stream.next_index + self._chunk <= due and not self._stop.is_set():
                count = self._chunk
                if self._total_samples is not None:
                    count = min(count, self._total_samples - self._stream.next_index)
                    if count <= 0:
                        self._ended = True
                        return
                    if self._stream.next_index + count == self._total_samples:
                        # the last chunk ends exactly at duration_s and says so
                        message.layout.dim = self._layout(count, last=True)
                first, positions, left, right = self._stream.next_chunk(count)
                data = array.array('d')
                data.frombytes(encode_chunk(first, positions, left, right).tobytes())
                message.data = data
                self._publisher.publish(message)
                self._sent_at = time.perf_counter()
                due = self._due(started)
            self._progress.wait(wait_s)


def main() -> int:
    """Entry point of the ``track_irregularity`` executable."""
    return run_node(TrackIrregularityNode)


if __name__ == '__main__':
    raise SystemExit(main())
