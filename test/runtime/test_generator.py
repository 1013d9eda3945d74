"""railvib_ros.runtime.generator: which chunk goes out when, on an injected clock."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from railvib_ros.protocol.flow import ProgressBook, simulator_report
from railvib_ros.runtime.generator import GeneratorRuntime, synthesizer_from_parameters
from railvib_ros.track.plausibility import load_rail_bounds, RailBounds
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer

RATE_HZ = 1000.0


@dataclass
class Ports:
    chunks: list[np.ndarray] = field(default_factory=list)
    last: list[bool] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    def missing_peers(self) -> list[str]:
        return []

    def publish_chunk(self, data: np.ndarray, *, last: bool) -> None:
        self.chunks.append(data)
        self.last.append(last)

    def wait_for_progress(self, timeout_s: float) -> None:
        pass

    def warn(self, message: str, *, key: str | None = None, period_s: float = 1.0) -> None:
        pass

    def fail(self, message: str) -> None:
        self.failures.append(message)


def _runtime(*, rate_scale: float = 1.0, chunk: int = 10, lead: int = 100,
             total: int | None = None, rail_bounds: RailBounds | None = None):
    clock = [0.0]
    synthesizer = RailProfileSynthesizer.from_preset(load_track_config().preset(None))
    book = ProgressBook()
    ports = Ports()
    runtime = GeneratorRuntime(stream=synthesizer.stream(), stream_id='s', rate_hz=RATE_HZ,
                               rate_scale=rate_scale, chunk_samples=chunk, lead_samples=lead,
                               total_samples=total, progress=book, ports=ports,
                               rail_bounds=rail_bounds, clock_s=lambda: clock[0])
    runtime.wait_to_start()
    return runtime, ports, book, clock


def _sent(ports: Ports) -> int:
    return sum(len(chunk) // 4 for chunk in ports.chunks)


def test_paced_chunks_go_out_lead_ahead_of_the_wall_clock_schedule():
    runtime, ports, _, clock = _runtime(rate_scale=2.0, lead=100)
    runtime.send_due()
    assert _sent(ports) == 100                         # the lead at once
    clock[0] = 0.5                                     # 0.5 s at 2 x real time: 1000 samples
    runtime.send_due()
    assert _sent(ports) == 1100
    indices = np.concatenate(ports.chunks).reshape(-1, 4)[:, 0]
    np.testing.assert_array_equal(indices, np.arange(1100))


def test_chunks_stay_a_window_ahead_of_the_slowest_consumer():
    runtime, ports, book, clock = _runtime(rate_scale=0.0, lead=100)
    book.add(simulator_report('/a/vehicle_simulator', 's', 49), clock[0])
    book.add(simulator_report('/b/vehicle_simulator', 's', 499), clock[0])
    runtime.send_due()
    assert _sent(ports) == 150                         # 49 + 1 + the 100-sample window
    book.add(simulator_report('/a/vehicle_simulator', 's', 999), clock[0])
    runtime.send_due()
    assert _sent(ports) == 600                         # now /b is the slowest


def test_unpaced_without_reports_sends_the_window_then_a_chunk_per_chunk_of_time():
    runtime, ports, _, clock = _runtime(rate_scale=0.0, chunk=10, lead=100)
    runtime.send_due()
    assert _sent(ports) == 100
    runtime.send_due()
    assert _sent(ports) == 100                         # nobody took any: wait
    clock[0] += 10 / RATE_HZ                           # a chunk's time later: one more
    runtime.send_due()
    assert _sent(ports) == 110


def test_a_finite_stream_says_so_on_its_last_chunk_and_ends():
    runtime, ports, _, clock = _runtime(rate_scale=0.0, chunk=10, lead=100, total=35)
    runtime.run()
    assert [len(chunk) // 4 for chunk in ports.chunks] == [10, 10, 10, 5]
    assert ports.last == [False, False, False, True] and runtime.ended


def test_the_parameters_override_the_preset_and_a_bad_band_is_one_line():
    from railvib_ros.errors import ConfigError
    from railvib_ros.nodes.parameters import node_defaults

    preset = load_track_config().preset(None)
    values = node_defaults('track_irregularity')
    overrides = {'seed': 3, 'speed_m_per_s': 10.0, 'sample_rate_hz': preset.sample_rate_hz,
                 'band_wavelength_m': '', 'scaling': preset.scaling.value,
                 'scaling_target_m': preset.scaling_target_m or 0.0}
    changed, _, _ = synthesizer_from_parameters(preset, values, overrides)
    assert changed.seed == 3 and changed.speed_m_per_s == 10.0
    with pytest.raises(ConfigError, match='band_wavelength_m must be "shortest,longest"'):
        synthesizer_from_parameters(preset, values, {**overrides, 'band_wavelength_m': '1'})


def test_the_stream_within_the_rail_bounds_goes_out_and_beyond_them_ends_the_node():
    runtime, ports, _, _ = _runtime(rate_scale=0.0, total=500, lead=1000,
                                    rail_bounds=load_rail_bounds())
    runtime.run()
    assert _sent(ports) == 500 and not ports.failures   # the default preset: a plausible rail
    # bounds the preset (~30 mm) leaves once its fade-in is past 1 mm: what went out is within
    # them, the first chunk beyond them does not go out, and the node is ended
    tight = RailBounds(max_height_m=1e-3, max_slope=0.2, max_curvature_per_m=100.0)
    runtime, ports, _, _ = _runtime(rate_scale=0.0, total=500, lead=1000, rail_bounds=tight)
    runtime.run()
    sent = np.concatenate(ports.chunks).reshape(-1, 4)
    assert np.abs(sent[:, 2:]).max() <= 1e-3 and _sent(ports) < 500
    assert len(ports.failures) == 1
    assert 'no plausible rail (rail height' in ports.failures[0]
