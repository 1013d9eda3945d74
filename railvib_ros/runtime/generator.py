"""The track generator's runtime: which chunk goes out when, without ROS.

:class:`GeneratorRuntime` is what the ``track_irregularity`` node runs on its streaming thread.
Chunks of the synthesised profile (:mod:`railvib_ros.protocol.stream` layout) go out at most
``lead_samples`` ahead of the slowest simulator that reports consuming them
(:mod:`railvib_ros.protocol.flow`), and, unless ``rate_scale`` is 0, no faster than
``rate_scale`` times real time (``lead_samples`` ahead of that wall-clock schedule): a real-time
consumer never waits, a lock-step one gets the stream as fast as it takes it, and none is ever
flooded. Streaming starts once the nodes of ``wait_for_nodes`` are ready; a finite stream
(``total_samples``) says so on its last chunk. The clock is injected.
"""
from __future__ import annotations

import dataclasses
import threading
import time
import warnings
from typing import Any, Callable, Mapping, Protocol

import numpy as np

from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.protocol.flow import ProgressBook
from railvib_ros.protocol.graph import TRACK_NODE
from railvib_ros.protocol.stream import encode_chunk
from railvib_ros.track.defects import defect_from_text
from railvib_ros.track.plausibility import RailBounds
from railvib_ros.track.presets import TrackPreset
from railvib_ros.track.scaling import ScalingMode
from railvib_ros.track.synthesis import RailProfileStream, RailProfileSynthesizer

__all__ = ['GeneratorPorts', 'GeneratorRuntime', 'synthesizer_from_parameters', 'WAIT_REPORT_S']

WAIT_REPORT_S = 2.0
"""Waiting longer than this (s) for the nodes of ``wait_for_nodes`` is logged (every 5 s)."""


class GeneratorPorts(Protocol):
    """What the runtime needs of its node."""

    def missing_peers(self) -> list[str]:
        """The nodes of ``wait_for_nodes`` not ready yet (text per node)."""

    def publish_chunk(self, data: np.ndarray, *, last: bool) -> None:
        """Publish one chunk's encoded rows; ``last``: the stream ends with it."""

    def wait_for_progress(self, timeout_s: float) -> None:
        """Sleep until the next progress report arrives, at most ``timeout_s``."""

    def warn(self, message: str, *, key: str | None = None, period_s: float = 1.0) -> None:
        """Log a warning; with a ``key``, at most once per ``period_s`` per key."""

    def fail(self, message: str) -> None:
        """End the node for a fault it cannot stream on (one fatal line, exit 1)."""


class GeneratorRuntime:
    """The generator's stream pacing (see the module docstring).

    Args:
        stream: the synthesised samples, in order.
        stream_id: this run's identity on the stream (the simulators' reports name it).
        rate_hz: samples per second of track time.
        rate_scale: at most this many times real time; 0: as fast as the consumers go.
        chunk_samples: samples per message.
        lead_samples: how far ahead of the consumers and of the schedule.
        total_samples: the stream's length (None: endless).
        progress: the consumers' progress reports.
        ports: the node's side.
        rail_bounds: the stream's own rail is checked against these before it goes out (the
            simulator would refuse it): a profile beyond them ends the node.
        clock_s: a monotonic clock (s).
    """

    def __init__(self, *, stream: RailProfileStream, stream_id: str, rate_hz: float,
                 rate_scale: float, chunk_samples: int, lead_samples: int,
                 total_samples: int | None, progress: ProgressBook, ports: GeneratorPorts,
                 rail_bounds: RailBounds | None = None,
                 clock_s: Callable[[], float] = time.monotonic) -> None:
        self._rail_bounds = rail_bounds
        self.stream = stream
        self.stream_id = stream_id
        self.rate_hz = rate_hz
        self.chunk_samples = chunk_samples
        self._rate_scale = rate_scale
        self._lead_samples = lead_samples
        self._total_samples = total_samples
        self._progress = progress
        self._ports = ports
        self._clock_s = clock_s
        self._window = max(lead_samples, 2 * chunk_samples)
        self._started_s = 0.0
        self._sent_at_s = -float('inf')
        self.missing: list[str] = []   # what streaming waits for (diagnostics)
        self.wait_began_s = clock_s()
        self.ended = False
        self.stop = threading.Event()

    def due(self) -> float:
        """The stream index up to which samples may go out now."""
        now_s = self._clock_s()
        due = float('inf') if self._rate_scale == 0 else (
            (now_s - self._started_s) * self.rate_hz * self._rate_scale + self._lead_samples)
        consumed = self._progress.consumed(self.stream_id, now_s)
        if consumed is not None:
            due = min(due, consumed + 1 + self._window)
        elif self._rate_scale == 0:
            # nobody says how far they are (not yet, or the simulator was killed): the first
            # window, then a chunk per chunk of real time, so that a consumer that joins gets
            # the stream going again (it stalled here for good before)
            next_index = self.stream.next_index
            trickle = now_s - self._sent_at_s >= self.chunk_samples / self.rate_hz
            due = max(self._window, next_index + self.chunk_samples if trickle else next_index)
        return due

    def wait_to_start(self) -> bool:
        """Wait for the peers of ``wait_for_nodes``; False if stopped meanwhile."""
        while (missing := self._ports.missing_peers()) and not self.stop.wait(0.01):
            self.missing = missing
            if self._clock_s() - self.wait_began_s > WAIT_REPORT_S:
                self._ports.warn(f'waiting for: {"; ".join(missing)}', key='peers',
                                 period_s=5.0)
        self.missing = []
        self._started_s = self._clock_s()
        return not self.stop.is_set()

    def send_due(self) -> bool:
        """Send every chunk that is due now; False once the stream has ended."""
        stream = self.stream
        while stream.next_index + self.chunk_samples <= self.due() and not self.stop.is_set():
            count = self.chunk_samples
            if self._total_samples is not None:
                count = min(count, self._total_samples - stream.next_index)
                if count <= 0:
                    self.ended = True
                    return False
            last = stream.next_index + count == self._total_samples
            first, positions_m, left_m, right_m = stream.next_chunk(count)
            if self._rail_bounds is not None:
                problem = self._rail_bounds.problem(positions_m,
                                                    np.column_stack([left_m, right_m]))
                if problem:
                    self._ports.fail(f'the profile at {positions_m[0]:.6g} m is no plausible '
                                     f'rail ({problem}; config/rail_bounds.yaml): not streamed')
                    return False
            self._ports.publish_chunk(encode_chunk(first, positions_m, left_m, right_m),
                                      last=last)
            self._sent_at_s = self._clock_s()
        return True

    def run(self) -> None:
        """Stream until the end or :meth:`stop` (the streaming thread)."""
        if not self.wait_to_start():
            return
        # a consumer's report, or half a chunk of the schedule, whichever comes first
        wait_s = (self.chunk_samples / self.rate_hz / self._rate_scale / 2
                  if self._rate_scale else 0.01)
        while not self.stop.is_set() and self.send_due():
            self._ports.wait_for_progress(wait_s)


def _band_override(text: str) -> tuple[float, float] | None:
    """Parse ``"shortest,longest"`` (m); ``""`` means no override."""
    if not text:
        return None
    try:
        shortest, longest = (float(part) for part in text.split(','))
    except ValueError:
        raise ConfigError(f'{TRACK_NODE}: parameter band_wavelength_m must be "shortest,longest" '
                          f'in m, got {text!r}') from None
    return shortest, longest


def synthesizer_from_parameters(preset: TrackPreset, values: Mapping[str, Any],
                                overrides: Mapping[str, Any]) -> tuple[
                                    TrackPreset, RailProfileSynthesizer, list]:
    """The preset with the generator's parameters (``values``; ``overrides`` of the preset's
    own) in effect, its synthesizer and the warnings its synthesis gave.

    Raises:
        ConfigError: a parameter or a combination that does not fit, in one line.
    """
    band = _band_override(overrides['band_wavelength_m'])
    try:
        defects = preset.defects + tuple(defect_from_text(text)
                                         for text in values['defects'])
    except ParameterRangeError as error:
        raise ConfigError(f'{TRACK_NODE}: parameter defects: {error}') from None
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
            raise ConfigError(f'{TRACK_NODE}: preset {preset.name} with the parameters in '
                              f'effect: {error}') from None
    return preset, synthesizer, caught
