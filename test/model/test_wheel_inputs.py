"""Mapping the front-axle profile to each wheel, each axle at its own track position."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.model.reconstruction import kernel, Reconstruction
from railvib_ros.model.wheel_inputs import (
    trailing_distances_m, WheelInputBuffer, wheel_inputs_from_samples)

QUINTIC = kernel(Reconstruction.QUINTIC_SPLINE)


def test_trailing_distances(physical):
    # axles 2.5 m apart in a bogie, bogie centres 18 m apart (l1 = 1.25, l2 = 9)
    np.testing.assert_allclose(trailing_distances_m(physical), [0.0, 2.5, 18.0, 20.5])


@pytest.mark.parametrize('rail, tolerance', [(QUINTIC, 1e-9),
                                             (kernel(Reconstruction.LINEAR), 1e-3)])
def test_trailing_axles_see_what_the_front_axle_saw(physical, rail, tolerance):
    # 22.22 m/s at 1 kHz puts axles 2 and 4 half a sample between samples: the smooth profile
    # there comes back from the quintic reconstruction to 1e-9 (a linear hold: 1e-3)
    spacing = 0.02222
    positions = spacing * np.arange(3000)
    left = np.sin(positions)          # any smooth profile, left ≠ right
    right = np.cos(3.0 * positions)
    heights = wheel_inputs_from_samples(physical, positions, left, right, kernel=rail)
    for axle, trailing in enumerate(trailing_distances_m(physical)):
        behind = positions - trailing
        valid = behind >= 10 * spacing
        np.testing.assert_allclose(heights[valid, 2 * axle], np.sin(behind[valid]),
                                   atol=tolerance)
        np.testing.assert_allclose(heights[valid, 2 * axle + 1], np.cos(3 * behind[valid]),
                                   atol=9 * tolerance)
        valid = behind >= 0
        # behind the first sample the rail is level at the first sample's height
        np.testing.assert_array_equal(heights[~valid, 2 * axle], left[0])
        np.testing.assert_array_equal(heights[~valid, 2 * axle + 1], right[0])


def test_buffer_compacts_without_changing_results(physical):
    trailing = trailing_distances_m(physical)
    small = WheelInputBuffer(trailing_m=trailing, kernel=QUINTIC, capacity=2048)
    positions = 0.02222 * np.arange(10000)
    profile = np.sin(0.7 * positions)
    expected = wheel_inputs_from_samples(physical, positions, profile, -profile, kernel=QUINTIC)
    for index, position in enumerate(positions):
        small.push(position, profile[index], -profile[index])
        np.testing.assert_array_equal(small.heights_at(position), expected[index])
    assert small.latest_position_m == pytest.approx(positions[-1])


def test_buffer_too_small_for_axle_spread(physical):
    buffer = WheelInputBuffer(trailing_m=trailing_distances_m(physical), kernel=QUINTIC,
                              capacity=100)
    with pytest.raises(OverflowError):
        for index in range(200):
            buffer.push(0.02 * index, 0.0, 0.0)


@pytest.mark.parametrize('block', [1, 7, 100])
def test_samples_pushed_ahead_in_blocks_give_the_same_heights(physical, block):
    # the node maps a chunk of samples at once: pushing samples ahead of a query changes
    # nothing (the front axle takes its own sample, the others lie far behind), also at a
    # varying speed, where every step has its own fractions; a small buffer compacts too
    trailing = trailing_distances_m(physical)
    rng = np.random.default_rng(3)
    positions = np.cumsum(rng.uniform(0.01, 0.03, 6000))
    left, right = np.sin(0.7 * positions), np.cos(1.3 * positions)
    one_by_one = WheelInputBuffer(trailing_m=trailing, kernel=QUINTIC, capacity=4096)
    expected = []
    for index, position in enumerate(positions):
        one_by_one.push(position, left[index], right[index])
        expected.append(one_by_one.heights_at(position))
    blocks = WheelInputBuffer(trailing_m=trailing, kernel=QUINTIC, capacity=4096)
    heights = []
    for begin in range(0, positions.size, block):
        part = slice(begin, begin + block)
        blocks.push_many(positions[part], left[part], right[part])
        heights.append(blocks.heights_at_many(positions[part]))
    np.testing.assert_allclose(np.vstack(heights), np.array(expected), rtol=0, atol=1e-15)
