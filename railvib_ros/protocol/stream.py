"""The irregularity stream protocol, without ROS: chunk layout, validation, continuity.

A chunk is a std_msgs/Float64MultiArray with two layout dimensions, ``samples`` (n) and
``index,position_m,left_m,right_m`` (4), and 4·n values in row-major order: per sample, the
sample index since the generator started, the front-axle track position (m) and the left and
right rail heights (m). The first dimension's label may carry the stream's identity and sample
rate, ``samples;stream=<id>;rate_hz=<rate>`` (our generator always sends both), and on the
last chunk of a stream that ends (the generator's ``duration_s``) ``;end=1``: the simulator
then takes the steps still waiting for look-ahead on the rail continued past the last sample
(flagged ``bridged``), so N samples give N steps. The generator
encodes with :func:`chunk_layout` and the simulator checks every chunk with
:class:`StreamMonitor` before anything reaches the model.

Continuity (what the simulator does with each chunk, :class:`Verdict`):

- the next chunk in order is accepted; its first position must follow the last one by about
  one sample spacing (within half a spacing);
- a gap of at most ``max_bridge_samples`` missing samples, with positions that agree with it,
  is bridged: the missing heights are synthesised as the smoothest continuation of the samples
  on either side (least squared third differences over :data:`BRIDGE_CONTEXT` samples each
  side: value, slope and curvature carry on, where a straight line would put kinks in the
  rail's slope) and flagged (``bridged``), so the rail never steps;
- a new stream (another stream id, or index 0 from a generator without ids) is a *restart*:
  a new segment begins, on which the model starts again at rest in static equilibrium; a
  chunk of a stream that was replaced is ``stale``;
- a chunk too far ahead in index or position, or whose sample spacing differs from the
  stream's by more than 1 % (the speed changed at once: the rail under the wheels would jump
  in vertical velocity), is refused (``implausible``) and kept as a candidate: if the next
  chunk continues the candidate, the stream has really moved and a new segment begins with
  both (``resync``); if it continues the old stream the candidate was a stray and is
  forgotten — either way the stream recovers within one chunk;
- a chunk behind the expected index (reordered, duplicate, or an old stream's stray) is
  dropped as ``stale``; one at another sample rate than the simulator's is refused
  (``rate_mismatch``), as are malformed and non-finite ones.
"""
from __future__ import annotations

import enum
import functools
from dataclasses import dataclass, field, replace

import numpy as np

from railvib_ros.track.plausibility import RailBounds

__all__ = ['CheckedChunk', 'chunk_layout', 'encode_chunk', 'SAMPLE_FIELD_COUNT',
           'SAMPLE_FIELDS_LABEL', 'SAMPLES_LABEL', 'StreamCounters', 'StreamMonitor', 'Verdict']

SAMPLES_LABEL = 'samples'
SAMPLE_FIELDS_LABEL = 'index,position_m,left_m,right_m'
SAMPLE_FIELD_COUNT = 4
BRIDGE_CONTEXT = 4
"""Samples on each side of a gap its bridge is fitted to."""
_SPACING_TOLERANCE = 0.01        # relative: a speed the vehicle can change to within a chunk
_POSITION_TOLERANCE = 0.5       # of a sample spacing: what "follows" means for positions
_RATE_TOLERANCE = 1e-6          # relative
_COUNTING = np.arange(2 ** 16, dtype=float)  # 0, 1, 2, …: a chunk's index offsets


def chunk_layout(sample_count: int, *, stream_id: str = '', rate_hz: float = 0.0,
                 ends_stream: bool = False) -> list[tuple[str, int, int]]:
    """Layout dimensions (label, size, stride) of a chunk of ``sample_count`` samples;
    ``ends_stream``: the stream's last chunk."""
    label = SAMPLES_LABEL
    if stream_id:
        label += f';stream={stream_id}'
    if rate_hz:
        label += f';rate_hz={rate_hz:.17g}'
    if ends_stream:
        label += ';end=1'
    return [(label, sample_count, sample_count * SAMPLE_FIELD_COUNT),
            (SAMPLE_FIELDS_LABEL, SAMPLE_FIELD_COUNT, SAMPLE_FIELD_COUNT)]


def encode_chunk(first_index: int, positions_m: np.ndarray, left_m: np.ndarray,
                 right_m: np.ndarray) -> np.ndarray:
    """Row-major chunk data for consecutive samples starting at ``first_index``."""
    indices = first_index + np.arange(len(positions_m), dtype=float)
    return np.column_stack([indices, positions_m, left_m, right_m]).ravel()


@functools.lru_cache(maxsize=64)
def _header(label: str) -> dict[str, str] | None:
    """The ``key=value`` fields of a samples label, or ``None`` if it is not one (a stream's
    chunks share their label: parsed once; the dict is not to be changed)."""
    name, *fields = label.split(';')
    if name != SAMPLES_LABEL:
        return None
    pairs = [entry.split('=', 1) for entry in fields]
    if any(len(pair) != 2 for pair in pairs):
        return None
    return dict(pairs)


class Verdict(str, enum.Enum):
    """What the simulator does with a chunk (see the module docstring)."""

    ACCEPTED = 'accepted'            # in order: queued
    GAP = 'gap'                      # a short gap: bridged, the bridged samples flagged
    RESTART = 'restart'              # a new stream: a new segment
    RESYNC = 'resync'                # the stream moved (confirmed by the next chunk): new segment
    IMPLAUSIBLE = 'implausible'      # too far ahead in index or position: refused, a candidate
    STALE = 'stale'                  # behind the expected index: dropped
    RATE_MISMATCH = 'rate_mismatch'  # another sample rate than the simulator's: refused
    MALFORMED = 'malformed'          # wrong layout, size or order inside the chunk: dropped
    NON_FINITE = 'non_finite'        # NaN or infinity: dropped
    IMPLAUSIBLE_RAIL = 'implausible_rail'  # heights beyond the rail's bounds: dropped
    OVERFLOW = 'overflow'            # the consumer's input queue is full: refused by it


@dataclass
class StreamCounters:
    """Per-verdict chunk counts, samples missing in gaps and samples synthesised to bridge."""

    chunks: dict[str, int] = field(default_factory=lambda: {v.value: 0 for v in Verdict})
    missing_samples: int = 0
    bridged_samples: int = 0


@dataclass(frozen=True)
class CheckedChunk:
    """A verdict and, unless the chunk was refused, the samples to queue.

    Attributes:
        samples: (n, 4): position (m), left and right rail height (m), bridged flag (0/1);
            ``None`` when the chunk is dropped or refused.
        new_segment: the samples begin a new segment (the model starts again at rest).
        ends_stream: the stream ends with these samples (its last chunk).
        reason: why a chunk was not simply accepted.
    """

    verdict: Verdict
    samples: np.ndarray | None
    new_segment: bool = False
    ends_stream: bool = False
    reason: str = ''


@dataclass(frozen=True)
class _Chunk:
    stream_id: str
    first: int
    rows: np.ndarray          # (n, 3): position, left, right


class StreamMonitor:
    """Validates chunks and keeps the stream continuous (see :class:`Verdict`).

    Args:
        rate_hz: the sample rate the consumer integrates at; a stream that states another is
            refused (``None``: not checked).
        max_bridge_samples: the longest gap (missing samples) that is bridged.
        rail_bounds: a chunk whose rail goes beyond these (also at its edge with the samples
            before it) is dropped (``None``: not checked).
    """

    def __init__(self, *, rate_hz: float | None = None, max_bridge_samples: int = 50,
                 rail_bounds: RailBounds | None = None) -> None:
        self.counters = StreamCounters()
        self._rail_bounds = rail_bounds
        self._rate_hz = rate_hz
        self._max_bridge = max_bridge_samples
        self._stream_id = ''
        self._next_index: int | None = None
        self._last = np.zeros(3)                  # position, left, right of the last sample
        self._tail: np.ndarray | None = None      # the last BRIDGE_CONTEXT samples, likewise
        self._spacing_m = 0.0
        self._candidate: _Chunk | None = None
        self._retired: set[str] = set()            # ids of streams that were replaced

    @property
    def stream_id(self) -> str:
        """The identity of the stream followed ('' before the first chunk or without ids)."""
        return self._stream_id

    @property
    def next_index(self) -> int | None:
        """The index of the next sample expected (None before the first chunk)."""
        return self._next_index

    def check(self, labels: list[str], sizes: list[int], data: np.ndarray) -> CheckedChunk:
        """Classify one chunk given its layout labels and sizes and its data array."""
        result = self._classify(labels, sizes, np.asarray(data, dtype=float))
        self.counters.chunks[result.verdict.value] += 1
        return result

    def _classify(self, labels: list[str], sizes: list[int], data: np.ndarray) -> CheckedChunk:
        header = _header(labels[0]) if len(labels) == 2 else None
        if header is None or labels[1] != SAMPLE_FIELDS_LABEL or len(sizes) != 2 \
                or sizes[1] != SAMPLE_FIELD_COUNT:
            return CheckedChunk(Verdict.MALFORMED, None, reason=f'layout {labels} {sizes}')
        count = sizes[0]
        if count < 1 or data.size != count * SAMPLE_FIELD_COUNT:
            return CheckedChunk(Verdict.MALFORMED, None,
                                reason=f'{data.size} values for {count} samples')
        if not np.isfinite(data).all():
            return CheckedChunk(Verdict.NON_FINITE, None, reason='NaN or infinite value')
        rate = header.get('rate_hz')
        if self._rate_hz and rate is not None:
            try:
                stated = float(rate)
            except ValueError:
                return CheckedChunk(Verdict.MALFORMED, None, reason=f'rate_hz {rate!r}')
            if abs(stated - self._rate_hz) > _RATE_TOLERANCE * self._rate_hz:
                return CheckedChunk(Verdict.RATE_MISMATCH, None,
                                    reason=f'stream at {stated:g} Hz, simulator integrates '
                                    f'{self._rate_hz:g} Hz samples')
        rows = data.reshape(count, SAMPLE_FIELD_COUNT)
        indices, positions = rows[:, 0], rows[:, 1]
        # (ndarray methods: 1 kHz of 10-sample chunks, where numpy's wrappers cost the most)
        counting = _COUNTING[:count] if count <= _COUNTING.size else np.arange(float(count))
        if (not float(indices[0]).is_integer() or (indices != indices[0] + counting).any()
                or (positions[1:] <= positions[:-1]).any()):
            return CheckedChunk(Verdict.MALFORMED, None,
                                reason='indices not consecutive or positions not increasing')
        chunk = _Chunk(header.get('stream', ''), int(indices[0]), rows[:, 1:].copy())
        if self._rail_bounds is not None:
            follows = chunk.stream_id == self._stream_id and chunk.first == self._next_index
            problem = self._rail_bounds.problem(
                chunk.rows[:, 0], chunk.rows[:, 1:], self._tail if follows else None)
            if problem:
                return CheckedChunk(Verdict.IMPLAUSIBLE_RAIL, None, reason=problem)
        checked = self._order(chunk)
        if checked.samples is not None and header.get('end') == '1':
            checked = replace(checked, ends_stream=True)
        return checked

    def _order(self, chunk: _Chunk) -> CheckedChunk:
        if self._next_index is None:
            return self._begin(chunk, Verdict.ACCEPTED, [chunk])
        if chunk.stream_id in self._retired:
            return CheckedChunk(Verdict.STALE, None,
                                reason=f'chunk of the earlier stream {chunk.stream_id}')
        if chunk.stream_id != self._stream_id or (
                not chunk.stream_id and chunk.first == 0 and self._next_index > 0):
            return self._begin(chunk, Verdict.RESTART, [chunk], reason='new stream')
        candidate = self._candidate
        if candidate is not None and self._continues(chunk, candidate):
            return self._begin(chunk, Verdict.RESYNC, [candidate, chunk],
                               reason=f'stream moved to index {candidate.first}')
        if chunk.first < self._next_index:
            return CheckedChunk(Verdict.STALE, None,
                                reason=f'index {chunk.first}, expected {self._next_index}')
        missing = chunk.first - self._next_index
        expected_m = self._last[0] + self._spacing_m * (missing + 1)
        agrees = (abs(chunk.rows[0, 0] - expected_m) <= _POSITION_TOLERANCE * self._spacing_m
                  if self._spacing_m > 0 else chunk.rows[0, 0] > self._last[0])
        if missing > self._max_bridge or not agrees:
            self._candidate = chunk
            return CheckedChunk(Verdict.IMPLAUSIBLE, None, reason=(
                f'index {chunk.first} at {chunk.rows[0, 0]:.6g} m, expected index '
                f'{self._next_index} at {self._last[0] + self._spacing_m:.6g} m '
                f'(bridging at most {self._max_bridge} samples)'))
        spacing_m = float(chunk.rows[1, 0] - chunk.rows[0, 0]) if len(chunk.rows) > 1 else (
            self._spacing_m)
        if abs(spacing_m - self._spacing_m) > _SPACING_TOLERANCE * abs(self._spacing_m):
            self._candidate = chunk
            return CheckedChunk(Verdict.IMPLAUSIBLE, None, reason=(
                f'sample spacing {spacing_m:.6g} m, the stream\'s is {self._spacing_m:.6g} m '
                '(a speed change at once)'))
        self._candidate = None
        samples = self._flagged(chunk.rows, 0.0)
        if missing:
            samples = np.vstack([self._bridge(chunk.rows, missing), samples])
            self.counters.missing_samples += missing
            self.counters.bridged_samples += missing
        self._advance(chunk)
        return CheckedChunk(Verdict.GAP if missing else Verdict.ACCEPTED, samples,
                            reason=f'{missing} samples bridged' if missing else '')

    def _continues(self, chunk: _Chunk, previous: _Chunk) -> bool:
        """``chunk`` follows ``previous`` directly (index and position)."""
        rows = previous.rows
        spacing = rows[-1, 0] - rows[-2, 0] if len(rows) > 1 else self._spacing_m
        step_m = chunk.rows[0, 0] - rows[-1, 0]
        return (chunk.stream_id == previous.stream_id
                and chunk.first == previous.first + len(rows)
                and (abs(step_m - spacing) <= _POSITION_TOLERANCE * spacing if spacing > 0
                     else step_m > 0))

    def _begin(self, chunk: _Chunk, verdict: Verdict, chunks: list[_Chunk], *,
               reason: str = '') -> CheckedChunk:
        """Start a new segment with ``chunks`` (consecutive)."""
        if self._stream_id and chunk.stream_id != self._stream_id:
            self._retired.add(self._stream_id)
        self._stream_id = chunk.stream_id
        self._candidate = None
        self._next_index = None
        self._tail = None
        for part in chunks:
            self._advance(part)
        samples = np.vstack([self._flagged(part.rows, 0.0) for part in chunks])
        return CheckedChunk(verdict, samples, new_segment=True, reason=reason)

    def _advance(self, chunk: _Chunk) -> None:
        rows = chunk.rows
        if len(rows) > 1:
            self._spacing_m = float(rows[1, 0] - rows[0, 0])
        elif self._next_index is not None:
            self._spacing_m = float(rows[0, 0] - self._last[0]) / (
                chunk.first - self._next_index + 1)
        self._next_index = chunk.first + len(rows)
        self._last = rows[-1].copy()
        tail = self._tail
        self._tail = (np.vstack([tail, rows])[-BRIDGE_CONTEXT:]
                      if tail is not None and len(rows) < BRIDGE_CONTEXT
                      else rows[-BRIDGE_CONTEXT:].copy())

    def _bridge(self, after: np.ndarray, missing: int) -> np.ndarray:
        """``missing`` (> 0) samples between the last ones and the rows ``after`` the gap:
        positions on the straight line, heights of least squared third difference."""
        weights = (np.arange(1, missing + 1) / (missing + 1))[:, None]
        bridge = self._last + weights * (after[0] - self._last)
        before, after = self._tail, after[:BRIDGE_CONTEXT]
        assert before is not None  # a gap follows an accepted chunk, which set the tail
        count = len(before) + missing + len(after)
        if count >= 4:
            third = np.diff(np.eye(count), n=3, axis=0)
            unknown = np.zeros(count, dtype=bool)
            unknown[len(before):len(before) + missing] = True
            known = np.vstack([before[:, 1:], after[:, 1:]])
            heights, *_ = np.linalg.lstsq(third[:, unknown], -third[:, ~unknown] @ known,
                                          rcond=None)
            bridge[:, 1:] = heights
        return self._flagged(bridge, 1.0)

    @staticmethod
    def _flagged(rows: np.ndarray, flag: float) -> np.ndarray:
        flagged = np.empty((len(rows), rows.shape[1] + 1))
        flagged[:, :-1] = rows
        flagged[:, -1] = flag
        return flagged
