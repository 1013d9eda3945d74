"""The irregularity stream protocol: layout, validation and continuity, case by case."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.protocol.stream import chunk_layout, encode_chunk, StreamMonitor, Verdict

SPACING_M = 0.02
RATE_HZ = 1000.0


def _chunk(first, count=10, start_m=None, left=None, stream_id='a', rate_hz=RATE_HZ):
    positions = (first if start_m is None else start_m) * SPACING_M + SPACING_M * np.arange(
        count)
    heights = 1e-4 * np.sin(positions) if left is None else left
    layout = chunk_layout(count, stream_id=stream_id, rate_hz=rate_hz)
    return ([d[0] for d in layout], [d[1] for d in layout],
            encode_chunk(first, positions, heights, -heights))


def _monitor(**kwargs):
    return StreamMonitor(rate_hz=RATE_HZ, max_bridge_samples=20, **kwargs)


def test_in_order_chunks_are_accepted_and_decoded():
    monitor = _monitor()
    first = monitor.check(*_chunk(0))
    second = monitor.check(*_chunk(10))
    assert first.verdict is second.verdict is Verdict.ACCEPTED
    assert first.new_segment and not second.new_segment
    positions = SPACING_M * np.arange(10, 20)
    np.testing.assert_allclose(second.samples[:, 0], positions)
    np.testing.assert_allclose(second.samples[:, 1], 1e-4 * np.sin(positions))
    np.testing.assert_array_equal(second.samples[:, 3], 0.0)   # not bridged
    assert monitor.counters.chunks['accepted'] == 2


def _quadratic(first, count=10):
    # a rail of constant curvature, 5e-3 1/m (heights in m over positions in m)
    positions = SPACING_M * (first + np.arange(count))
    return 2.5e-3 * (positions - 0.3) ** 2


def test_a_short_gap_is_bridged_smoothly_and_flagged():
    monitor = _monitor()
    monitor.check(*_chunk(0, left=_quadratic(0)))
    result = monitor.check(*_chunk(20, left=_quadratic(20)))   # 10 samples missing
    assert result.verdict is Verdict.GAP and not result.new_segment
    assert len(result.samples) == 20
    np.testing.assert_array_equal(result.samples[:10, 3], 1.0)
    np.testing.assert_array_equal(result.samples[10:, 3], 0.0)
    np.testing.assert_allclose(result.samples[:, 0], SPACING_M * np.arange(10, 30))
    # the rail of constant curvature goes on through the gap, where a straight line between
    # the samples either side would leave kinks in its slope (hub acceleration spikes)
    np.testing.assert_allclose(result.samples[:10, 1], _quadratic(10), rtol=0, atol=1e-15)
    np.testing.assert_allclose(result.samples[:10, 2], -_quadratic(10), rtol=0, atol=1e-15)
    assert monitor.counters.missing_samples == monitor.counters.bridged_samples == 10


def test_a_speed_change_at_once_is_refused_then_a_new_segment():
    monitor = _monitor()
    monitor.check(*_chunk(0))
    labels, sizes, data = _chunk(10)
    rows = data.reshape(-1, 4).copy()
    rows[:, 1] = rows[0, 1] + 2 * (rows[:, 1] - rows[0, 1])   # twice the spacing
    refused = monitor.check(labels, sizes, rows.ravel())
    assert refused.verdict is Verdict.IMPLAUSIBLE and 'speed change' in refused.reason
    following = rows.copy()
    following[:, 0] += 10
    following[:, 1] += 10 * 2 * SPACING_M
    moved = monitor.check(labels, sizes, following.ravel())
    assert moved.verdict is Verdict.RESYNC and moved.new_segment


def test_a_long_gap_begins_a_new_segment_once_the_stream_confirms_it():
    monitor = _monitor()
    monitor.check(*_chunk(0))
    far = monitor.check(*_chunk(100))                          # 90 missing > 20
    assert far.verdict is Verdict.IMPLAUSIBLE and far.samples is None
    moved = monitor.check(*_chunk(110))
    assert moved.verdict is Verdict.RESYNC and moved.new_segment
    np.testing.assert_allclose(moved.samples[:, 0], SPACING_M * np.arange(100, 120))
    assert monitor.check(*_chunk(120)).verdict is Verdict.ACCEPTED


@pytest.mark.parametrize('stray', [
    {'first': 1_000_000},                                      # index far ahead
    {'first': 10, 'start_m': 50_000_000},                      # position far ahead (1e6 m)
    {'first': 10, 'start_m': 13},                              # position a few samples off
])
def test_a_single_stray_chunk_is_refused_and_the_stream_goes_on(stray):
    monitor = _monitor()
    monitor.check(*_chunk(0))
    assert monitor.check(*_chunk(**stray)).verdict is Verdict.IMPLAUSIBLE
    after = monitor.check(*_chunk(10))                         # the real stream continues
    assert after.verdict is Verdict.ACCEPTED and not after.new_segment
    assert monitor.check(*_chunk(20)).verdict is Verdict.ACCEPTED


@pytest.mark.parametrize('first', [0, 5, 10])
def test_stale_duplicate_or_old_index_0_chunk_is_dropped(first):
    monitor = _monitor()
    for index in (0, 10, 20):
        monitor.check(*_chunk(index))
    assert monitor.check(*_chunk(first)).verdict is Verdict.STALE
    assert monitor.check(*_chunk(30)).verdict is Verdict.ACCEPTED


def test_a_new_stream_is_a_restart_and_a_new_segment():
    monitor = _monitor()
    monitor.check(*_chunk(0))
    monitor.check(*_chunk(10))
    result = monitor.check(*_chunk(0, start_m=500, stream_id='b'))
    assert result.verdict is Verdict.RESTART and result.new_segment
    np.testing.assert_allclose(result.samples[:, 0], SPACING_M * np.arange(500, 510))
    assert monitor.check(*_chunk(10, start_m=510, stream_id='b')).verdict is Verdict.ACCEPTED
    # a stray of the replaced stream is stale: it neither restarts nor splices anything
    assert monitor.check(*_chunk(20, stream_id='a')).verdict is Verdict.STALE
    assert monitor.check(*_chunk(20, start_m=520, stream_id='b')).verdict is Verdict.ACCEPTED


def test_index_0_without_stream_ids_is_a_restart():
    monitor = _monitor()
    monitor.check(*_chunk(0, stream_id=''))
    monitor.check(*_chunk(10, stream_id=''))
    assert monitor.check(*_chunk(0, stream_id='')).verdict is Verdict.RESTART


def test_another_sample_rate_is_refused_with_a_reason():
    monitor = _monitor()
    monitor.check(*_chunk(0))
    result = monitor.check(*_chunk(10, rate_hz=2000.0))
    assert result.verdict is Verdict.RATE_MISMATCH and result.samples is None
    assert '2000 Hz' in result.reason and '1000 Hz' in result.reason
    assert monitor.check(*_chunk(10)).verdict is Verdict.ACCEPTED
    # a stream that states no rate is not checked
    assert monitor.check(*_chunk(20, rate_hz=0.0)).verdict is Verdict.ACCEPTED


def test_malformed_and_non_finite_are_dropped():
    monitor = _monitor()
    labels, sizes, data = _chunk(0)
    assert monitor.check(['x', 'y'], sizes, data).verdict is Verdict.MALFORMED
    assert monitor.check(['samples;stream', labels[1]], sizes, data).verdict \
        is Verdict.MALFORMED
    assert monitor.check(labels, [10, 3], data).verdict is Verdict.MALFORMED
    assert monitor.check(labels, sizes, data[:-1]).verdict is Verdict.MALFORMED
    shuffled = data.reshape(10, 4)[::-1].ravel()
    assert monitor.check(labels, sizes, shuffled).verdict is Verdict.MALFORMED
    poisoned = data.copy()
    poisoned[6] = np.nan
    assert monitor.check(labels, sizes, poisoned).verdict is Verdict.NON_FINITE
    poisoned[6] = np.inf
    assert monitor.check(labels, sizes, poisoned).verdict is Verdict.NON_FINITE
    assert monitor.counters.chunks['malformed'] == 5
    assert monitor.counters.chunks['non_finite'] == 2
    # nothing dropped moved the expected index
    assert monitor.check(*_chunk(0)).verdict is Verdict.ACCEPTED


def test_one_sample_chunks_learn_the_spacing():
    monitor = _monitor()
    verdicts = [monitor.check(*_chunk(index, count=1)).verdict for index in range(5)]
    assert verdicts == [Verdict.ACCEPTED] * 5


def test_the_last_chunk_of_a_stream_says_it_ends_it():
    monitor = _monitor()
    labels, sizes, data = _chunk(0)
    assert not monitor.check(labels, sizes, data).ends_stream
    layout = chunk_layout(10, stream_id='a', rate_hz=RATE_HZ, ends_stream=True)
    assert layout[0][0] == f'samples;stream=a;rate_hz={RATE_HZ:.17g};end=1'
    last = monitor.check([d[0] for d in layout], [d[1] for d in layout], _chunk(10)[2])
    assert last.verdict is Verdict.ACCEPTED and last.ends_stream and not last.new_segment
