"""railvib_ros.runtime.input_queue: the simulator's checked queue, segments on step bounds."""
from __future__ import annotations

import numpy as np

from railvib_ros.protocol.stream import chunk_layout, encode_chunk, StreamMonitor, Verdict
from railvib_ros.runtime.input_queue import InputQueue


def _chunk(first: int, count: int, stream_id: str = 'a', rate_hz: float = 1000.0):
    index = first + np.arange(count)
    layout = chunk_layout(count, stream_id=stream_id, rate_hz=rate_hz)
    return ([d[0] for d in layout], [d[1] for d in layout],
            encode_chunk(first, index * 0.02, np.zeros(count), np.zeros(count)))


def _queue(per_step: int = 1, max_samples: int | None = None) -> InputQueue:
    return InputQueue(StreamMonitor(rate_hz=1000.0 * per_step, max_bridge_samples=50),
                      samples_per_step=per_step, max_queue_samples=max_samples)


def test_samples_are_queued_with_their_segment_and_end_flags():
    queue = _queue()
    queue.put_chunk(*_chunk(0, 10))
    steps = queue.take(wait=False, max_steps=100)
    assert [s[0].begins_segment for s in steps] == [True] + [False] * 9
    assert not any(s[0].ends_stream for s in steps)
    assert [s[0].position_m for s in steps] == list(np.arange(10) * 0.02)
    assert queue.consumed_index() == 9 and queue.take(wait=False) is None


def test_a_new_segment_begins_with_a_step_and_is_taken_first():
    queue = _queue(per_step=10)
    rate = 10000.0
    queue.put_chunk(*_chunk(0, 25, rate_hz=rate))      # 2 whole steps and 5 samples
    queue.put_chunk(*_chunk(0, 20, stream_id='b', rate_hz=rate))   # a restarted generator
    assert queue.dropped_samples == 5                   # the partial step of the old segment
    first = queue.take(wait=False, max_steps=10)
    assert len(first) == 2                              # the new segment is not in this take
    second = queue.take(wait=False, max_steps=10)
    assert second[0][0].begins_segment and len(second) == 2


def test_a_chunk_that_does_not_fit_a_full_queue_is_refused_whole_and_the_rail_not_cut():
    queue = _queue(max_samples=15)
    queue.put_chunk(*_chunk(0, 10))
    assert queue.put_chunk(*_chunk(10, 10)).verdict is Verdict.OVERFLOW
    assert queue.dropped_samples == 10 and len(queue) == 10   # the queued rail stays whole
    assert queue.monitor.counters.chunks['overflow'] == 1
    positions = [step[0].position_m for step in queue.take(wait=False, max_steps=100)]
    assert positions == list(np.arange(10) * 0.02)
    # the next chunk that fits follows a gap: bridged, flagged
    checked = queue.put_chunk(*_chunk(20, 10))
    assert checked.verdict is Verdict.GAP and checked.samples[:10, 3].all()


def test_take_waits_at_most_its_timeout_and_close_wakes_it():
    queue = _queue()
    assert queue.take(wait=True, timeout_s=0.01) is None
    queue.close()
    assert queue.take(wait=True, timeout_s=10.0) is None   # at once: closed
