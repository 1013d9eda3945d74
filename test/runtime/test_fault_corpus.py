"""The bad-input corpus: every stream fault users met, through the simulator's whole input path.

Each case corrupts the default stream (default vehicle and track presets, the node's chunks of
10 samples) the way a fault does and feeds it, chunk by chunk, to the runtime the simulator
node runs (:class:`railvib_ros.runtime.simulator.SimulatorRuntime`: its input queue, segment
alignment, stepping and records). Every case asserts the verdict
(the refusal or the handling), the counters, and outputs that are finite and physically
bounded: no hub acceleration beyond 1.1 times the largest of the same run without the fault
(the criterion of the fault issue). The node over DDS is covered by the graph tests
(test/nodes/test_vehicle_simulator.py, test/nodes/test_faults.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from railvib_ros.protocol.stream import chunk_layout, encode_chunk
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer

CHUNK, CHUNKS = 10, 300     # 3 s of the default 1 kHz stream
FAULT_AT = 150              # chunk where the fault strikes (1.5 s: the vehicle has settled)
RATE_HZ = 1000.0
BOUND = 1.1                 # max |hub acceleration| relative to the unfaulted run


@dataclass
class Chunk:
    """One message: layout labels and sizes, and the data."""

    labels: list[str]
    sizes: list[int]
    data: np.ndarray


def _stream(stream_id: str = 'a', start_m: float = 0.0, seed: int | None = None,
            count: int = CHUNKS, rate_hz: float = RATE_HZ) -> list[Chunk]:
    """The generator's chunks (its synthesis, layout and identity)."""
    synthesizer = RailProfileSynthesizer.from_preset(load_track_config().preset(None),
                                                     seed=seed, fade_in_start_m=start_m)
    samples = synthesizer.stream(start_m=start_m)
    chunks = []
    for _ in range(count):
        first, positions, left, right = samples.next_chunk(CHUNK)
        layout = chunk_layout(CHUNK, stream_id=stream_id, rate_hz=rate_hz)
        chunks.append(Chunk([d[0] for d in layout], [d[1] for d in layout],
                            encode_chunk(first, positions, left, right)))
    return chunks


@dataclass
class Run:
    accel: np.ndarray          # (steps, 8) m/s²
    force: np.ndarray          # (steps, 8) N
    step_index: np.ndarray
    segment: np.ndarray
    bridged: np.ndarray
    chunks: dict[str, int]
    bridged_samples: int


def _run(chunks: list[Chunk], make_runtime, feed_and_step) -> Run:
    """The simulator node's runtime (config/nodes.yaml's real-time settings) on ``chunks``:
    each message in, then every step the queue holds, as the stepping thread takes them."""
    runtime, ports, _ = make_runtime()
    feed_and_step(runtime, [(chunk.labels, chunk.sizes, chunk.data) for chunk in chunks])
    steps = ports.steps
    counters = runtime.inputs.monitor.counters
    return Run(accel=np.array([s.result.hub_acceleration_m_per_s2 for s in steps]),
               force=np.array([s.result.contact_force_n for s in steps]),
               step_index=np.array([s.step_index for s in steps]),
               segment=np.array([s.segment for s in steps]),
               bridged=np.array([s.bridged for s in steps]),
               chunks={k: v for k, v in counters.chunks.items() if v},
               bridged_samples=counters.bridged_samples)


@pytest.fixture(scope='module')
def clean(runtime_factory, feed) -> Run:
    return _run(_stream(), runtime_factory, feed)


def _bounded(run: Run, clean: Run) -> None:
    assert np.all(np.isfinite(run.accel)) and np.all(np.isfinite(run.force))
    peak, clean_peak = np.abs(run.accel).max(), np.abs(clean.accel).max()
    assert peak <= BOUND * clean_peak, (peak, clean_peak)
    np.testing.assert_array_equal(run.step_index, np.arange(1, run.step_index.size + 1))


def _restarted_generator() -> list[Chunk]:
    # kill -9 and restart: a new identity, index 0 at position 0 again
    return _stream()[:FAULT_AT] + _stream(stream_id='b', seed=11)


def _with(chunks: list[Chunk], at: int, *replacement: Chunk) -> list[Chunk]:
    return chunks[:at] + list(replacement) + chunks[at + 1:]


def _edited(chunk: Chunk, *, labels=None, sizes=None, data=None) -> Chunk:
    return Chunk(labels or list(chunk.labels), sizes or list(chunk.sizes),
                 chunk.data.copy() if data is None else data)


def _shifted(chunk: Chunk, *, index: float = 0.0, position_m: float = 0.0) -> Chunk:
    data = chunk.data.reshape(-1, 4).copy()
    data[:, 0] += index
    data[:, 1] += position_m
    return _edited(chunk, data=data.ravel())


def _respaced(chunks: list[Chunk], factor: float) -> list[Chunk]:
    """The chunks with the positions after the first one's start ``factor`` times as far apart
    (the vehicle sped up at once: the same rail heights at other positions)."""
    start = chunks[0].data[1]
    out = []
    for chunk in chunks:
        data = chunk.data.reshape(-1, 4).copy()
        data[:, 1] = start + factor * (data[:, 1] - start)
        out.append(_edited(chunk, data=data.ravel()))
    return out


def _non_finite(chunk: Chunk, value: float) -> Chunk:
    data = chunk.data.copy()
    data[6] = value
    return _edited(chunk, data=data)


def _heights_plus(chunk: Chunk, height_m: float, *, sample: int | None = None) -> Chunk:
    """The chunk with ``height_m`` added to both rails (of one ``sample``, or all)."""
    data = chunk.data.reshape(-1, 4).copy()
    data[slice(None) if sample is None else sample, 2:] += height_m
    return _edited(chunk, data=data.ravel())


def _huge_chunk(samples: int) -> Chunk:
    """A valid chunk of ``samples`` samples continuing the stream at the fault (20 MB at
    625 000): more than the real-time queue holds."""
    first = FAULT_AT * CHUNK
    index = first + np.arange(samples, dtype=float)
    layout = chunk_layout(samples, stream_id='a', rate_hz=RATE_HZ)
    zeros = np.zeros(samples)
    return Chunk([d[0] for d in layout], [d[1] for d in layout],
                 encode_chunk(first, CLEAN[FAULT_AT].data[1] + index * 0.02222, zeros, zeros))


CLEAN = _stream()
CASES = {
    # name: (chunks, expected non-zero verdict counts besides 'accepted', segments, bridged)
    'generator restarted': (_restarted_generator(), {'restart': 1}, 2, 0),
    'one chunk lost': (CLEAN[:FAULT_AT] + CLEAN[FAULT_AT + 1:], {'gap': 1}, 1, CHUNK),
    'five chunks lost (the bridge limit)': (CLEAN[:FAULT_AT] + CLEAN[FAULT_AT + 5:],
                                            {'gap': 1}, 1, 5 * CHUNK),
    'joined a running stream': (CLEAN[FAULT_AT:], {}, 1, 0),
    'speed doubled at once': (CLEAN[:FAULT_AT] + _respaced(CLEAN[FAULT_AT:], 2.0),
                              {'implausible': 1, 'resync': 1}, 2, 0),
    'a long gap (1 s)': (CLEAN[:FAULT_AT] + CLEAN[FAULT_AT + 100:],
                         {'implausible': 1, 'resync': 1}, 2, 0),
    'chunk repeated': (CLEAN[:FAULT_AT + 1] + CLEAN[FAULT_AT:], {'stale': 1}, 1, 0),
    'two chunks swapped': (CLEAN[:FAULT_AT] + [CLEAN[FAULT_AT + 1], CLEAN[FAULT_AT]]
                           + CLEAN[FAULT_AT + 2:], {'gap': 1, 'stale': 1}, 1, CHUNK),
    'stray index-0 chunk of the stream': (_with(CLEAN, FAULT_AT, CLEAN[0]),
                                          {'stale': 1, 'gap': 1}, 1, CHUNK),
    'one chunk at index +1e6': (_with(CLEAN, FAULT_AT, _shifted(CLEAN[FAULT_AT], index=1e6)),
                                {'implausible': 1, 'gap': 1}, 1, CHUNK),
    'one chunk at +1e6 m': (_with(CLEAN, FAULT_AT, _shifted(CLEAN[FAULT_AT], position_m=1e6)),
                            {'implausible': 1, 'gap': 1}, 1, CHUNK),
    'stream at 2 kHz': (CLEAN[:FAULT_AT] + _stream(stream_id='c', rate_hz=2000.0)[:20],
                        {'rate_mismatch': 20}, 1, 0),
    'NaN height': (_with(CLEAN, FAULT_AT, _non_finite(CLEAN[FAULT_AT], float('nan'))),
                   {'non_finite': 1, 'gap': 1}, 1, CHUNK),
    'infinite height': (_with(CLEAN, FAULT_AT, _non_finite(CLEAN[FAULT_AT], float('inf'))),
                        {'non_finite': 1, 'gap': 1}, 1, CHUNK),
    'wrong field label': (_with(CLEAN, FAULT_AT, _edited(CLEAN[FAULT_AT], labels=[
        CLEAN[0].labels[0], 'index,left_m,right_m,position_m'])), {'malformed': 1, 'gap': 1},
        1, CHUNK),
    'size disagrees with data': (_with(CLEAN, FAULT_AT, _edited(CLEAN[FAULT_AT], sizes=[
        CHUNK + 1, 4])), {'malformed': 1, 'gap': 1}, 1, CHUNK),
    'data cut short': (_with(CLEAN, FAULT_AT, _edited(CLEAN[FAULT_AT], data=CLEAN[
        FAULT_AT].data[:-3])), {'malformed': 1, 'gap': 1}, 1, CHUNK),
    'empty message': (_with(CLEAN, FAULT_AT, Chunk([], [], np.zeros(0))),
                      {'malformed': 1, 'gap': 1}, 1, CHUNK),
    # well-formed, finite, and no rail (config/rail_bounds.yaml): refused, bridged
    'one sample 1 m high': (_with(CLEAN, FAULT_AT, _heights_plus(CLEAN[FAULT_AT], 1.0, sample=4)),
                            {'implausible_rail': 1, 'gap': 1}, 1, CHUNK),
    'a chunk 1 m high': (_with(CLEAN, FAULT_AT, _heights_plus(CLEAN[FAULT_AT], 1.0)),
                         {'implausible_rail': 1, 'gap': 1}, 1, CHUNK),
    'a chunk 1e6 m high': (_with(CLEAN, FAULT_AT, _heights_plus(CLEAN[FAULT_AT], 1.0e6)),
                           {'implausible_rail': 1, 'gap': 1}, 1, CHUNK),
    'a chunk 0.3 m above the rail before it': (
        _with(CLEAN, FAULT_AT, _heights_plus(CLEAN[FAULT_AT], 0.3)),
        {'implausible_rail': 1, 'gap': 1}, 1, CHUNK),
    # a second generator from 1.5 s on, its chunks between the first one's: the newest stream
    # is followed, the other's chunks are stale (docs/ros_graph.md; the node also counts the
    # second publisher on the graph: test/nodes/test_diagnostics.py)
    'a second generator': (CLEAN[:FAULT_AT] + [chunk for pair in zip(
        CLEAN[FAULT_AT:], _stream(stream_id='b', seed=11)) for chunk in pair],
        {'restart': 1, 'stale': CHUNKS - FAULT_AT - 1}, 2, 0),  # the first before b's
    # a valid 20 MB chunk: beyond the real-time queue, refused whole; the stream goes on
    'a 625 000-sample chunk': (CLEAN[:FAULT_AT] + [_huge_chunk(625_000)] + CLEAN[FAULT_AT:],
                               {'overflow': 1}, 1, 0),
}


@pytest.mark.parametrize('name', list(CASES))
def test_fault_is_refused_or_handled_and_outputs_stay_physical(name, clean, runtime_factory,
                                                               feed):
    chunks, verdicts, segments, bridged = CASES[name]
    run = _run(chunks, runtime_factory, feed)
    got = {k: v for k, v in run.chunks.items() if k != 'accepted'}
    assert got == verdicts
    assert run.segment.max() + 1 == segments
    assert run.bridged_samples == bridged
    assert run.bridged.sum() >= bridged  # the bridged samples' steps are flagged
    _bounded(run, clean)


@pytest.mark.parametrize('max_queue_s', [10.0, 1.0])   # config/nodes.yaml's, the smallest
def test_a_burst_beyond_the_queue_is_refused_chunk_by_chunk_and_never_cuts_the_rail(
        clean, runtime_factory, feed, max_queue_s):
    # 10 000 chunks at once (100 s of track) before the stepping thread takes any: the queue
    # (max_queue_s) takes what fits, refuses the rest whole; the stream that goes on after
    # them is a new segment, the model never steps across a cut
    runtime, ports, _ = runtime_factory(max_queue_s=max_queue_s)
    burst = _stream(count=10_000)
    feed(runtime, [(c.labels, c.sizes, c.data) for c in burst[:FAULT_AT]])
    for chunk in burst[FAULT_AT:]:
        runtime.put_chunk(chunk.labels, chunk.sizes, chunk.data)
    later = _stream(count=10_000 + 300)[10_000:]
    feed(runtime, [(c.labels, c.sizes, c.data) for c in later])
    status = runtime.status()
    queued = int(max_queue_s * RATE_HZ) // CHUNK  # what the queue holds, in chunks
    assert status['chunks']['overflow'] >= 10_000 - FAULT_AT - queued - 1
    assert status['chunks']['resync'] == 1 and status['segments'] == 2
    steps = ports.steps
    accel = np.array([s.result.hub_acceleration_m_per_s2 for s in steps])
    np.testing.assert_array_equal([s.step_index for s in steps], np.arange(1, len(steps) + 1))
    assert np.abs(accel).max() <= BOUND * np.abs(clean.accel).max()


KS3_CHANGES = {
    # name: {chunk after FAULT_AT: Ks3 (N/m)}, asked for at once (stiffness_ramp_s 0)
    'to the stiff end at once': {0: 1.0e10},               # 16x the unfaulted peak, ramped 0
    'to the soft end and back at once': {0: 1.0e7, 200: 1.0e10},
    'toggled across the range every 0.1 s': {number: (1.0e7, 1.0e10)[number // 10 % 2]
                                             for number in range(0, 2 * CHUNKS - FAULT_AT, 10)},
}


@pytest.mark.parametrize('name', list(KS3_CHANGES))
def test_live_ks3_jumps_stay_within_the_unfaulted_runs(name, runtime_factory, feed):
    # the Ks3 fault of the issue inside the physical preset's range (1e2 is refused now): each
    # change is ramped at the stated pace per decade (vehicle.yaml) whatever stiffness_ramp_s
    # asks, so the hubs never see more than the runs at a fixed Ks3 do
    changes = KS3_CHANGES[name]
    chunks = [(c.labels, c.sizes, c.data) for c in _stream(count=2 * CHUNKS)]
    runtime, ports, _ = runtime_factory(stiffness_ramp_s=0.0)
    feed(runtime, chunks[:FAULT_AT])
    for number, chunk in enumerate(chunks[FAULT_AT:]):
        if number in changes:
            runtime.change_elastic_layer(stiffness_n_per_m=changes[number])
        feed(runtime, [chunk])
    accel = np.array([s.result.hub_acceleration_m_per_s2 for s in ports.steps])
    assert runtime.status()['stiffness_changes'] == len(changes)
    references = []
    for stiffness_n_per_m in (1.0e7, 1.0e8, 1.0e10):   # 1e8: the preset's
        fixed, fixed_ports, _ = runtime_factory(stiffness_n_per_m=stiffness_n_per_m)
        feed(fixed, chunks)
        references.append(np.abs([s.result.hub_acceleration_m_per_s2
                                  for s in fixed_ports.steps]).max())
    assert np.all(np.isfinite(accel)) and np.abs(accel).max() <= BOUND * max(references)
