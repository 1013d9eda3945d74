"""Mapping one rail profile, sampled at the front axle, to the rail height under each wheel.

Axle j runs ``offset_j`` metres behind the front axle (2·l1, 2·l2, 2·l2 + 2·l1), so it meets
the profile the front axle met ``offset_j / speed`` seconds earlier. Between the samples the
profile is continued by the same reconstruction the integrator uses
(:mod:`railvib_ros.model.reconstruction`; a wheel exactly at a sample takes the sample); the
trailing axles are metres behind the newest sample, so their look-ahead is always there.
Behind the first sample of the stream the rail is taken as level at the first sample's height,
so a run that starts in static equilibrium on the first rail heights
(``VehicleSimulator.start_on_rail``) starts without a jump, wherever the stream begins.
"""
from __future__ import annotations

import numpy as np

from railvib_ros.model.assembly import axle_offsets_m, AXLE_COUNT
from railvib_ros.model.parameters import VehicleParameters
from railvib_ros.model.reconstruction import ReconstructionKernel

__all__ = ['trailing_distances_m', 'wheel_inputs_from_samples', 'WheelInputBuffer']

_AT_SAMPLE = 1e-9  # a query this close (in sample intervals) to a sample takes the sample
_BLOCK_SAMPLES = 1000  # samples mapped at once offline (a block far shorter than the buffer)


def trailing_distances_m(params: VehicleParameters) -> np.ndarray:
    """Distance of axles 1-4 behind the front axle (m): 0, 2·l1, 2·l2, 2·l2 + 2·l1."""
    offsets = axle_offsets_m(params)
    return offsets[0] - offsets


class WheelInputBuffer:
    """History of the front-axle profile samples, queried at every axle's track position.

    Samples are pushed in increasing track position; :meth:`heights_at` reconstructs the
    left and right rail between samples with ``kernel`` and returns the 8 wheel inputs in
    WHEEL_NAMES order (axle1_left, axle1_right, axle2_left, …).
    """

    def __init__(self, *, trailing_m: np.ndarray, kernel: ReconstructionKernel,
                 capacity: int = 1 << 16) -> None:
        self._trailing_m = np.asarray(trailing_m, dtype=float)
        self._kernel = kernel
        self._offsets = np.arange(-kernel.history, kernel.lookahead + 2)
        self._span_m = float(self._trailing_m.max())
        self._positions = np.empty(capacity)
        self._rails = np.empty((capacity, 2))        # left, right
        self._start = 0
        self._end = 0
        # at a steady speed every axle keeps its fraction of a sample: weights are reused
        self._fraction_key = b''
        self._weights = np.zeros((self._trailing_m.size, 1, self._offsets.size))

    @property
    def latest_position_m(self) -> float | None:
        """Track position of the newest sample, ``None`` before the first."""
        return float(self._positions[self._end - 1]) if self._end > self._start else None

    def push(self, position_m: float, left_m: float, right_m: float) -> None:
        """Append one sample; positions must increase (the caller checks the stream order)."""
        if self._end == self._positions.shape[0]:
            self._compact()
        self._positions[self._end] = position_m
        self._rails[self._end] = left_m, right_m
        self._end += 1

    def push_many(self, positions_m: np.ndarray, left_m: np.ndarray,
                  right_m: np.ndarray) -> None:
        """Append samples (as :meth:`push` on each). Room is made before the first of them,
        so every query between the previous newest sample and these finds its samples."""
        count = len(positions_m)
        if self._end + count > self._positions.shape[0]:
            self._compact()
            if self._end + count > self._positions.shape[0]:
                raise OverflowError('wheel input buffer too small for these samples')
        self._positions[self._end:self._end + count] = positions_m
        self._rails[self._end:self._end + count, 0] = left_m
        self._rails[self._end:self._end + count, 1] = right_m
        self._end += count

    def _compact(self) -> None:
        """Drop samples the rear axle has passed and move the rest to the buffer start."""
        newest = self._positions[self._end - 1]
        keep_from = int(np.searchsorted(self._positions[self._start:self._end],
                                        newest - self._span_m, side='right')) - 1
        keep_from -= self._kernel.history
        start = self._start + max(keep_from, 0)
        count = self._end - start
        if count >= self._positions.shape[0]:
            raise OverflowError('wheel input buffer too small for the axle spread')
        for array in (self._positions, self._rails):
            array[:count] = array[start:self._end]
        self._start, self._end = 0, count

    def _weights_at(self, fraction: np.ndarray) -> np.ndarray:
        """Weights (queries, axles, 1, window) for fractions (queries, axles), or (axles, 1,
        window) for all queries when they share one row (a steady speed); a wheel at a sample
        (to 1e-9) takes the sample itself."""
        if np.all(fraction == fraction[0]):
            key = fraction[0].tobytes()
            if key != self._fraction_key:
                self._fraction_key = key
                self._weights = self._one_hot_at_samples(fraction[0])[:, None, :]
            return self._weights
        return self._one_hot_at_samples(fraction)[..., None, :]

    def _one_hot_at_samples(self, fraction: np.ndarray) -> np.ndarray:
        weights = self._kernel.weights_at(fraction)
        at_sample = (fraction < _AT_SAMPLE) | (fraction > 1.0 - _AT_SAMPLE)
        weights[at_sample] = 0.0
        weights[at_sample, self._kernel.history + (fraction[at_sample] > 0.5)] = 1.0
        return weights

    def heights_at(self, front_position_m: float) -> np.ndarray:
        """Rail heights under the 8 wheels when the front axle is at ``front_position_m``."""
        return self.heights_at_many(np.array([front_position_m]))[0]

    def heights_at_many(self, front_positions_m: np.ndarray) -> np.ndarray:
        """Rail heights (queries, 8) under the wheels for each front-axle position."""
        positions = self._positions[self._start:self._end]
        rails = self._rails[self._start:self._end]
        last = len(positions) - 1
        count = len(front_positions_m)
        if last == 0:
            return np.tile(rails[0], (count, len(self._trailing_m)))
        query = np.asarray(front_positions_m, dtype=float)[:, None] - self._trailing_m
        # np.clip costs several µs on 4 values; minimum/maximum do the same here
        start = np.minimum(np.maximum(np.searchsorted(positions, query, side='right') - 1, 0),
                           last - 1)
        low = positions[start]
        fraction = (query - low) / (positions[start + 1] - low)
        # rounded to 1e-9 of a sample (a 1e-9 relative change of a weight at most), so that a
        # steady stream reuses the weights
        fraction = np.round(np.minimum(np.maximum(fraction, 0.0), 1.0), 9)
        window = np.minimum(np.maximum(start[..., None] + self._offsets, 0), last)
        values = rails[window]                                 # (queries, axles, window, 2)
        return (self._weights_at(fraction) @ values).reshape(count, -1)


def wheel_inputs_from_samples(params: VehicleParameters, positions_m: np.ndarray,
                              left_m: np.ndarray, right_m: np.ndarray, *,
                              kernel: ReconstructionKernel) -> np.ndarray:
    """Rail heights (N, 8) under each wheel for front-axle profile samples (N each).

    Step k has the front axle at ``positions_m[k]``; this is the same mapping the simulator
    node applies to the live stream, sample by sample.
    """
    buffer = WheelInputBuffer(trailing_m=trailing_distances_m(params), kernel=kernel)
    heights = np.empty((len(positions_m), 2 * AXLE_COUNT))
    for begin in range(0, len(positions_m), _BLOCK_SAMPLES):
        block = slice(begin, begin + _BLOCK_SAMPLES)
        buffer.push_many(positions_m[block], left_m[block], right_m[block])
        heights[block] = buffer.heights_at_many(positions_m[block])
    return heights
