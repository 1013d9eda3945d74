"""The simulator's input path: a chunk checked, its samples queued, segments aligned to steps.

:class:`InputQueue` is what the simulator node runs on each irregularity message (no ROS): the
chunk goes through :class:`~railvib_ros.protocol.stream.StreamMonitor`; accepted samples are
queued as :class:`QueuedSample` rows. A new segment begins with an output step: the old
segment's last samples that do not fill a step are dropped (counted). In real time the queue
holds at most ``max_queue_samples``: a chunk that does not fit is refused whole (verdict
``overflow``, counted) before the stream's checks see it, so the model's input is never cut
inside: the next chunk that fits follows a gap, bridged or a new segment like any lost chunk.
The stepping thread takes whole steps' samples: a new segment only first in a take, the end of
the stream only last.
"""
from __future__ import annotations

import collections
import threading
from typing import NamedTuple

import numpy as np

from railvib_ros.protocol.stream import CheckedChunk, StreamMonitor, Verdict

__all__ = ['InputQueue', 'QueuedSample']


class QueuedSample(NamedTuple):
    """One stream sample waiting for its step (the first four are what the follower reads)."""

    position_m: float
    left_m: float
    right_m: float
    bridged: float            # 1.0: synthesised across a gap (stream.py), else 0.0
    begins_segment: bool      # the first sample of a new segment
    ends_stream: bool         # the stream's last sample (the rail is continued past it)


class InputQueue:
    """Checked, queued input of the stepping thread (thread-safe).

    Args:
        monitor: the stream's checks (its rate is the model's input rate).
        samples_per_step: stream samples per output step.
        max_queue_samples: real time: most samples kept waiting (None: no bound, lock-step).
    """

    def __init__(self, monitor: StreamMonitor, *, samples_per_step: int,
                 max_queue_samples: int | None) -> None:
        self.monitor = monitor
        self._per_step = samples_per_step
        self._queue: collections.deque[QueuedSample] = collections.deque()
        self._capacity = max_queue_samples
        self._condition = threading.Condition()
        self.dropped_samples = 0    # at a segment's end (a partial step) and in refused chunks
        self._closed = False

    def __len__(self) -> int:
        return len(self._queue)

    def put_chunk(self, labels: list[str], sizes: list[int], data: np.ndarray) -> CheckedChunk:
        """Check one message and queue its samples; return the verdict."""
        count = sizes[0] if sizes else 0
        if self._capacity is not None and len(self._queue) + count > self._capacity:
            self.monitor.counters.chunks[Verdict.OVERFLOW.value] += 1
            self.dropped_samples += count
            return CheckedChunk(Verdict.OVERFLOW, None, reason=(
                f'{count} samples do not fit the input queue ({len(self._queue)} of '
                f'{self._capacity} waiting): refused, the next chunk follows a gap'))
        checked = self.monitor.check(labels, sizes, data)
        if checked.samples is None:
            return checked
        rows = checked.samples.tolist()  # plain floats: unpacked per step, fastest as lists
        last = len(rows) - 1
        samples = [QueuedSample(position_m, left_m, right_m, bridged,
                                begins_segment=checked.new_segment and index == 0,
                                ends_stream=checked.ends_stream and index == last)
                   for index, (position_m, left_m, right_m, bridged) in enumerate(rows)]
        with self._condition:
            if checked.new_segment:
                for _ in range(len(self._queue) % self._per_step):
                    self._queue.pop()
                    self.dropped_samples += 1
            self._queue.extend(samples)
            self._condition.notify()
        return checked

    def consumed_index(self) -> int | None:
        """The stream index of the last sample taken off the queue (None before any chunk)."""
        next_index = self.monitor.next_index
        return None if next_index is None else next_index - len(self._queue) - 1

    def wait_for_input(self, timeout_s: float) -> bool:
        """Wait until at least one sample is queued (or :meth:`close`); True if one is."""
        with self._condition:
            self._condition.wait_for(lambda: self._queue or self._closed, timeout=timeout_s)
            return bool(self._queue)

    def short_of_a_step(self) -> bool:
        """Fewer samples queued than one output step takes."""
        return len(self._queue) < self._per_step

    def take(self, *, wait: bool, max_steps: int = 1,
             timeout_s: float = 0.1) -> list[list[QueuedSample]] | None:
        """Up to ``max_steps`` output steps' samples (a list per step), at least one; None if
        there is not a whole step (after waiting up to ``timeout_s`` when ``wait``)."""
        per_step = self._per_step
        queue = self._queue
        with self._condition:
            if wait:
                self._condition.wait_for(lambda: len(queue) >= per_step or self._closed,
                                         timeout=timeout_s)
            steps: list[list[QueuedSample]] = []
            while len(steps) < max_steps and len(queue) >= per_step and not (
                    steps and (queue[0].begins_segment or steps[-1][-1].ends_stream)):
                steps.append([queue.popleft() for _ in range(per_step)])
            return steps or None

    def close(self) -> None:
        """Wake every waiting :meth:`take` (the stepping thread stops)."""
        with self._condition:
            self._closed = True
            self._condition.notify_all()
