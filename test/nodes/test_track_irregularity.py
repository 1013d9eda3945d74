"""Graph tests of the track_irregularity generator: a node process over real DDS (own domain).

Every expected sample comes from the synthesizer itself, built the way the node builds it
(``RailProfileSynthesizer.from_preset(preset, seed=…, fade_in_start_m=start)`` streamed from
``start`` in chunks of ``chunk_samples``): the node is an adapter and must add nothing.
"""
from __future__ import annotations

import contextlib
import threading
import time
import warnings
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from railvib_ros.protocol import graph
from railvib_ros.harness.graph_runner import CLIENT_NODE, GraphRunner, Spinner, wait_until
from railvib_ros.nodes.common import STREAM_QOS
from railvib_ros.nodes.readiness import ReadinessReporter
from railvib_ros.nodes.parameters import node_defaults
from railvib_ros.protocol.stream import SAMPLE_FIELDS_LABEL, SAMPLES_LABEL
from railvib_ros.track.defects import IsolatedDip
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer

TRACK = graph.TRACK_NODE
CHUNK = node_defaults(TRACK)['chunk_samples']  # config/nodes.yaml
UNPACED_CHUNK = node_defaults(TRACK)['unpaced_chunk_samples']  # ... at rate_scale 0
DEFAULT_RATE_HZ = 1000.0  # sample_rate_hz of the default preset fra_class_5_metro
DEFAULT_SEED = 5     # seed of fra_class_5_metro (config/track.yaml)
LEAD_S = node_defaults(TRACK)['lead_s']  # config/nodes.yaml, what the node streams with
PROBE = {'wait_for_nodes': [CLIENT_NODE]}  # the generator streams to the test's probe node


class StreamReader:
    """Chunks of ``/railvib/track/irregularity`` received by a node of the test process.

    The node must be spun by someone (the probe fixture, or :func:`_other_graph`).
    """

    def __init__(self, node) -> None:
        self.chunks: list[tuple[list[str], list[int], np.ndarray, float]] = []
        self._lock = threading.Lock()
        self.subscription = node.create_subscription(
            Float64MultiArray, graph.IRREGULARITY_TOPIC, self._on_chunk, STREAM_QOS)

    def _on_chunk(self, message: Float64MultiArray) -> None:
        received = time.monotonic()
        with self._lock:
            self.chunks.append(([d.label for d in message.layout.dim],
                                [d.size for d in message.layout.dim],
                                np.array(message.data, dtype=float), received))

    def snapshot(self) -> list[tuple[list[str], list[int], np.ndarray, float]]:
        with self._lock:
            return list(self.chunks)

    def sample_count(self) -> int:
        return sum(chunk[2].size // 4 for chunk in self.snapshot())

    def samples(self) -> np.ndarray:
        """All samples so far, (N, 4): index, position (m), left (m), right (m)."""
        chunks = self.snapshot()
        if not chunks:
            return np.zeros((0, 4))
        return np.concatenate([chunk[2].reshape(-1, 4) for chunk in chunks])


def _reference(*, preset: str | None = None, seed: int | None = None, start_m: float = 0.0,
               count: int, chunk: int = CHUNK) -> np.ndarray:
    """The synthesizer's own stream, (count, 4), chunked as the node chunks it."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')  # SpectrumValidityWarning of the paper presets
        synthesizer = RailProfileSynthesizer.from_preset(
            load_track_config().preset(preset), seed=seed, fade_in_start_m=start_m)
    stream = synthesizer.stream(start_m=start_m)
    rows = []
    while stream.next_index < count:
        first, positions, left, right = stream.next_chunk(min(chunk, count - stream.next_index))
        rows.append(np.column_stack([first + np.arange(len(positions)), positions, left,
                                     right]))
    return np.concatenate(rows)


def _no_traceback(node) -> None:
    assert 'Traceback' not in node.stderr(), node.stderr()


@contextlib.contextmanager
def _other_graph(tmp_path: Path, label: str) -> Iterator[tuple[GraphRunner, StreamReader]]:
    """A second graph (own runner and domain) with a spun StreamReader of the test process."""
    import rclpy

    with GraphRunner(log_dir=tmp_path / label) as runner:
        node = rclpy.create_node(f'railvib_test_{label}', context=runner.client_context())
        ReadinessReporter(node)
        reader = StreamReader(node)
        try:
            with Spinner(node):
                yield runner, reader
        finally:
            node.destroy_node()


def test_stream_is_the_synthesizers_stream(graph_runner, probe):
    # seed, start and defect overrides; 0.505 s at 1 kHz = 505 samples: full chunks and
    # one of 5; a 2 mm cosine dip on the left rail 5 m in
    start_m = 120.0
    dip = IsolatedDip(position_m=125.0, depth_m=0.002, length_m=0.5, rail='left')
    reader = StreamReader(probe.node)
    node = graph_runner.start(TRACK, parameters={
        'seed': 7, 'start_position_m': start_m, 'duration_s': 0.505, 'rate_scale': 4.0,
        'defects': ['dip position_m=125 depth_m=0.002 length_m=0.5 rail=left'], **PROBE})
    probe.wait_until(lambda: reader.sample_count() >= 505, timeout_s=30.0)
    probe.wait(0.5)  # nothing may follow the last sample
    chunks = reader.snapshot()
    # one stream identity for the whole run, and the sample rate, in the samples label; the
    # last chunk says it ends the stream
    stream_label = chunks[0][0][0]
    assert stream_label.startswith(SAMPLES_LABEL + ';stream=')
    assert stream_label.endswith(';rate_hz=1000')
    for count, (labels, sizes, data, _) in enumerate(chunks, start=1):
        end = ';end=1' if count == len(chunks) else ''
        assert labels == [stream_label + end, SAMPLE_FIELDS_LABEL]
        assert sizes == [data.size // 4, 4] and data.size % 4 == 0
    assert [sizes[0] for _, sizes, _, _ in chunks] == [CHUNK] * (505 // CHUNK) + [505 % CHUNK]
    samples = reader.samples()
    assert samples.shape == (505, 4)  # exactly duration x rate samples
    np.testing.assert_array_equal(samples[:, 0], np.arange(505))
    expected = _reference(seed=7, start_m=start_m, count=505)
    expected[:, 2] += dip.heights(expected[:, 1])
    assert dip.heights(expected[:, 1]).min() < -0.0019    # the dip lies in the stream
    np.testing.assert_allclose(samples[:, 1], expected[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(samples[:, 2:], expected[:, 2:], rtol=0, atol=1e-12)
    # the overrides took effect: not the preset's seed, and the profile fades in at start_m
    assert samples[0, 1] == start_m and np.all(samples[0, 2:] == 0.0)
    assert np.abs(samples[:, 2:] - _reference(start_m=start_m, count=505)[:, 2:]).max() > 0
    assert node.process.poll() is None  # the stream ended, the node keeps running
    assert graph_runner.stop() == {TRACK: 0}
    _no_traceback(node)


def test_same_seed_same_stream_other_seed_other_stream(tmp_path):
    # three generators in three domains at once: seeds 3, 3 and 4, 0.3 s of track each
    count = 300
    with contextlib.ExitStack() as stack:
        graphs = [stack.enter_context(_other_graph(tmp_path, f'run{i}')) for i in range(3)]
        for index, ((runner, _), seed) in enumerate(zip(graphs, (3, 3, 4))):
            runner.start(TRACK, parameters={'seed': seed, 'duration_s': 0.3, 'rate_scale': 4.0,
                                            'wait_for_nodes': [f'railvib_test_run{index}']})
        for _, reader in graphs:
            wait_until(lambda reader=reader: reader.sample_count() >= count, timeout_s=30.0)
        first, again, other = (reader.samples() for _, reader in graphs)
        for runner, _ in graphs:
            assert runner.stop() == {TRACK: 0}
    assert first.shape == again.shape == other.shape == (count, 4)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first[:, :2], other[:, :2])  # same indices and positions
    assert not np.allclose(first[:, 2:], other[:, 2:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(first, _reference(seed=3, count=count), rtol=0, atol=1e-12)


@pytest.mark.parametrize('rate_scale, duration_s', [(1.0, 3.0), (4.0, 10.0)])
def test_pacing_follows_rate_scale(graph_runner, probe, rate_scale, duration_s):
    # chunks are due at elapsed wall time x rate x rate_scale, lead_s x rate samples ahead
    reader = StreamReader(probe.node)
    graph_runner.start(TRACK, parameters={'duration_s': duration_s, 'rate_scale': rate_scale,
                                          **PROBE})
    total = int(duration_s * DEFAULT_RATE_HZ)
    probe.wait_until(lambda: reader.sample_count() >= total, timeout_s=30.0 + duration_s)
    chunks = reader.snapshot()
    first_index = np.array([chunk[2][0] for chunk in chunks])
    received = np.array([chunk[3] for chunk in chunks])
    # after the lead burst (plus 0.2 s of margin) chunk k is due at the schedule's start +
    # its first index / (rate x rate_scale): its lag behind that is the schedule's offset plus
    # its delivery delay. A stall of the host (50-200 ms several times per 10 s here, longer
    # on a loaded one) delays some chunks, which then catch up; the most promptly delivered
    # chunk of the first fifth and of the last show the schedule itself
    steady = first_index >= (LEAD_S + 0.2 * rate_scale) * DEFAULT_RATE_HZ
    rate = rate_scale * DEFAULT_RATE_HZ
    index, at = first_index[steady], received[steady]
    lag = at - index / rate
    fifth = max(1, lag.size // 5)
    early = int(np.argmin(lag[:fifth]))
    late = lag.size - fifth + int(np.argmin(lag[-fifth:]))
    measured = (index[late] - index[early]) / (at[late] - at[early])
    # the rate, and no drift: the promptest chunks' lag the same at the end as at the start
    assert measured == pytest.approx(rate, rel=0.1), (measured, lag[early], lag[late])
    if rate_scale == 1.0:
        # the lead: the stream runs lead_s of track ahead of the wall clock (from the first
        # chunk's arrival); any chunk delivered without delay shows all of it, none more (a
        # late first chunk may add up to 0.3 s on a loaded machine)
        ahead = first_index + CHUNK - DEFAULT_RATE_HZ * (received - received[0])
        assert LEAD_S * DEFAULT_RATE_HZ <= ahead.max() <= (LEAD_S + 0.3) * DEFAULT_RATE_HZ
    assert graph_runner.stop() == {TRACK: 0}


def test_nothing_is_published_before_every_waited_for_node_is_ready(graph_runner, probe):
    import rclpy

    first = StreamReader(probe.node)
    node = graph_runner.start(TRACK, parameters={
        'wait_for_nodes': [CLIENT_NODE, 'railvib_test_second'], 'duration_s': 0.5,
        'rate_scale': 2.0})
    probe.wait_until(lambda: first.subscription.get_publisher_count() >= 1, timeout_s=30.0)
    # one of the two waited-for nodes is there and matched: the generator must not start, and
    # says what it waits for
    probe.wait_until(lambda: 'waiting for: /railvib_test_second: no ready report' in
                     node.stderr(), timeout_s=10.0)
    assert first.snapshot() == []
    second_node = rclpy.create_node('railvib_test_second', context=probe.node.context)
    second = StreamReader(second_node)
    ReadinessReporter(second_node)
    probe.spin_also(second_node)
    probe.wait_until(lambda: first.sample_count() >= 500 and second.sample_count() >= 500,
                     timeout_s=30.0)
    for reader in (first, second):
        samples = reader.samples()
        assert samples[0, 0] == 0  # index 0 arrives first: nobody missed the start
        np.testing.assert_array_equal(samples[:, 0], np.arange(500))
    np.testing.assert_array_equal(first.samples(), second.samples())
    assert 'ready: streaming' in node.stderr()
    assert graph_runner.stop() == {TRACK: 0}
    _no_traceback(node)


@pytest.mark.parametrize('override, message', [
    ({'track_preset': 'bumpy'}, "unknown preset 'bumpy'"),
    # paper_condition_1's 500-1100 Hz band needs more than 2200 Hz sampling (track.yaml)
    ({'track_preset': 'paper_condition_1', 'sample_rate_hz': 1000.0},
     'Nyquist frequency 500 Hz of 1000 Hz sampling; use a sample rate above 2200 Hz'),
    ({'band_wavelength_m': 'abc'}, 'band_wavelength_m must be "shortest,longest"'),
    ({'band_wavelength_m': '5.0,1.0'}, 'wavelength band is empty or inverted'),
    ({'scaling': 'loud'}, 'scaling must be one of none, rms, peak'),
    ({'defects': ['dip position_m=3 depth_m=-1 length_m=1']},
     'parameter defects: depth_m must be a finite number > 0'),
    ({'scaling': 'rms'}, 'scaling rms needs scaling_target_m'),  # fra presets: no target
    ({'track_config_file': '/nonexistent/track.yaml'}, 'cannot read'),
])
def test_bad_configuration_stops_start_up_with_one_line(start_up, override, message):
    # the executable's entry point in the test process (the process: the test below)
    code, lines = start_up(TRACK, override)
    assert code == 2 and len(lines) == 1 and message in lines[0], (code, lines)
    assert lines[0].startswith('track_irregularity: error: '), lines


def test_bad_configuration_ends_the_process_with_one_line_and_exit_2(graph_runner):
    node = graph_runner.start(TRACK, parameters={'track_preset': 'bumpy'})
    assert node.process.wait(timeout=60) == 2
    lines = node.stderr().strip().splitlines()
    assert len(lines) == 1 and "unknown preset 'bumpy'" in lines[0], lines
    assert lines[0].startswith('track_irregularity: error: ') and node.stdout() == '', lines


def test_preset_outside_the_spectrum_validity_only_warns(graph_runner, probe):
    # paper_condition_1: 2.0-4.4 cm wavelengths, outside eq. 19's validity (track.yaml);
    # 10 kHz sampling: 0.1 s = 1000 samples, in chunks of 100
    reader = StreamReader(probe.node)
    node = graph_runner.start(TRACK, parameters={
        'track_preset': 'paper_condition_1', 'duration_s': 0.1, 'chunk_samples': 100, **PROBE})
    probe.wait_until(lambda: reader.sample_count() >= 1000, timeout_s=30.0)
    probe.wait_until(lambda: 'lies outside' in node.stderr(), timeout_s=5.0)
    assert node.process.poll() is None
    samples = reader.samples()
    assert samples.shape == (1000, 4)
    expected = _reference(preset='paper_condition_1', count=1000, chunk=100)
    np.testing.assert_allclose(samples, expected, rtol=0, atol=1e-12)
    assert graph_runner.stop() == {TRACK: 0}
    _no_traceback(node)


def test_read_only_parameters_are_refused_live(graph_runner, probe):
    reader = StreamReader(probe.node)
    node = graph_runner.start(TRACK, parameters={'duration_s': 4.0, **PROBE})
    probe.wait_until(lambda: reader.sample_count() >= 500, timeout_s=30.0)
    for name, value in (('seed', 9), ('rate_scale', 2.0), ('track_preset', 'german_low_metro'),
                        ('duration_s', 0.0)):
        result = probe.set_parameter(TRACK, name, value)
        assert not result.successful, name
        assert 'read-only' in result.reason and name in result.reason, result.reason
    before = reader.sample_count()
    probe.wait_until(lambda: reader.sample_count() >= before + 300, timeout_s=10.0)
    # the stream went on unchanged: still the preset's seed, consecutive from 0
    samples = reader.samples()
    np.testing.assert_array_equal(samples[:, 0], np.arange(len(samples)))
    np.testing.assert_allclose(samples, _reference(count=len(samples)), rtol=0, atol=1e-12)
    assert graph_runner.stop() == {TRACK: 0}
    _no_traceback(node)


@pytest.mark.parametrize('moment', ['starting', 'waiting_for_nodes', 'streaming'])
def test_sigint_exits_0_without_traceback(graph_runner, probe, moment):
    reader = StreamReader(probe.node)
    node = graph_runner.start(TRACK, parameters={'wait_for_nodes': [CLIENT_NODE] + (
        ['nobody'] if moment == 'waiting_for_nodes' else [])})
    if moment == 'waiting_for_nodes':
        probe.wait_until(lambda: reader.subscription.get_publisher_count() >= 1,
                         timeout_s=30.0)
    elif moment == 'streaming':
        probe.wait_until(lambda: reader.sample_count() >= 200, timeout_s=30.0)
    assert graph_runner.stop() == {TRACK: 0}
    _no_traceback(node)


def test_uncapped_without_a_reporting_consumer_the_stream_trickles_on(graph_runner, probe):
    # rate_scale 0 paces to the simulators' progress reports; with none (none yet, or the
    # simulator was killed) the first lead goes out, then a chunk per chunk of real time, so a
    # consumer joining later still gets the stream
    reader = StreamReader(probe.node)
    graph_runner.start(TRACK, parameters={'duration_s': 2.0, 'rate_scale': 0.0, **PROBE})
    probe.wait_until(lambda: reader.sample_count() >= 2000, timeout_s=30.0)
    chunks = reader.snapshot()
    first_index = np.array([chunk[2][0] for chunk in chunks])
    received = np.array([chunk[3] for chunk in chunks])
    np.testing.assert_array_equal(first_index, np.arange(0, 2000, UNPACED_CHUNK))
    trickle = received[first_index >= LEAD_S * DEFAULT_RATE_HZ + 100]
    # about real time after the lead (not a flood, not a stall)
    rate = (trickle.size - 1) * UNPACED_CHUNK / (trickle[-1] - trickle[0])
    assert 0.5 * DEFAULT_RATE_HZ < rate < 1.5 * DEFAULT_RATE_HZ, rate
    assert graph_runner.stop() == {TRACK: 0}
