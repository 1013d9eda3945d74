"""Wheel flats (railvib_ros.model.wheel_flats) against their defining formulas."""
from __future__ import annotations

import math

import numpy as np
import pytest

from railvib_ros.errors import ParameterRangeError
from railvib_ros.model.wheel_flats import WheelFlat, wheel_flat_from_text, wheel_flat_heights


def test_a_fresh_flat_is_the_gap_between_the_wheel_circle_and_its_chord():
    # plane geometry: a chord of length L in a circle of radius R lies sqrt(R² - L²/4) from
    # the centre; at offset u from its middle the circle is sqrt(R² - u²) from the centre, so
    # the gap there is the difference, at the middle the sagitta (0.694 mm for 50 mm on
    # R = 0.45 m, twice the L²/(16 R) of a rounded flat of the same length)
    radius, length = 0.45, 0.05
    flat = WheelFlat(wheel='axle2_right', length_m=length, wheel_radius_m=radius)
    sagitta = radius - math.sqrt(radius ** 2 - (length / 2) ** 2)
    assert flat.effective_depth_m == pytest.approx(sagitta, rel=1e-12)
    assert sagitta == pytest.approx(0.694e-3, abs=1e-6)
    assert sagitta == pytest.approx(length ** 2 / (8 * radius), rel=1e-3)
    turn = 2 * math.pi * radius
    for u in (0.0, 0.01, -0.02, 0.025):
        gap = math.sqrt(radius ** 2 - u ** 2) - math.sqrt(radius ** 2 - (length / 2) ** 2)
        rolled = np.array([length / 2 + u, length / 2 + u + 3 * turn])
        np.testing.assert_allclose(flat.heights(rolled), -gap, rtol=1e-12, atol=1e-18)
    assert not flat.heights(np.array([0.06, turn - 0.01])).any()
    wheels = [f'axle{a}_{s}' for a in range(1, 5) for s in ('left', 'right')]
    heights = wheel_flat_heights([flat], wheels, np.full(3, length / 2))
    assert heights.shape == (3, 8) and not np.delete(heights, 3, axis=1).any()
    assert heights[:, 3] == pytest.approx(-sagitta)


def test_a_rounded_flat_is_a_haversine_of_its_depth_repeating_every_turn():
    # Newton & Clark (1979): the worn flat of length L and depth d; without a depth the one of
    # a fresh flat of length L/sqrt(2) worn round, L²/(16 R)
    flat = WheelFlat(wheel='axle2_right', length_m=0.05, wheel_radius_m=0.42, shape='rounded')
    assert flat.effective_depth_m == pytest.approx(0.05 ** 2 / (16 * 0.42))
    fresh = WheelFlat(wheel='axle2_right', length_m=0.05 / math.sqrt(2), wheel_radius_m=0.42)
    assert flat.effective_depth_m == pytest.approx(fresh.effective_depth_m, rel=1e-3)
    turn = 2 * math.pi * 0.42
    middle = np.array([0.025, 0.025 + turn, 0.025 + 7 * turn])
    np.testing.assert_allclose(flat.heights(middle), -flat.effective_depth_m, rtol=1e-12)
    np.testing.assert_allclose(flat.heights(np.array([0.0125])), -flat.effective_depth_m / 2,
                               rtol=1e-12)
    deep = WheelFlat(wheel='axle2_right', length_m=0.05, wheel_radius_m=0.42, shape='rounded',
                     depth_m=4e-4)
    assert deep.heights(np.array([0.025]))[0] == pytest.approx(-4e-4)


def test_a_flat_refuses_a_depth_its_shape_does_not_take():
    with pytest.raises(ParameterRangeError, match='give shape=rounded with depth_m'):
        WheelFlat(wheel='axle1_left', length_m=0.05, wheel_radius_m=0.45, depth_m=1e-3)
    with pytest.raises(ParameterRangeError, match='shape must be one of fresh, rounded'):
        WheelFlat(wheel='axle1_left', length_m=0.05, wheel_radius_m=0.45, shape='square')


def test_a_wheel_flat_from_text_names_a_known_wheel():
    wheels = ('axle1_left', 'axle1_right')
    flat = wheel_flat_from_text('axle1_right length_m=0.05 start_m=1.5', wheel_radius_m=0.45,
                                wheel_names=wheels)
    assert flat == WheelFlat(wheel='axle1_right', length_m=0.05, wheel_radius_m=0.45,
                             start_m=1.5)
    with pytest.raises(ParameterRangeError, match="wheel flat on 'axle9_left': wheels are"):
        wheel_flat_from_text('axle9_left length_m=0.05', wheel_radius_m=0.45,
                             wheel_names=wheels)
    with pytest.raises(ParameterRangeError, match='unexpected keyword'):
        wheel_flat_from_text('axle1_left size=0.05', wheel_radius_m=0.45, wheel_names=wheels)
    rounded = wheel_flat_from_text('axle1_left length_m=0.07 shape=rounded depth_m=0.0004',
                                   wheel_radius_m=0.45, wheel_names=wheels)
    assert rounded == WheelFlat(wheel='axle1_left', length_m=0.07, wheel_radius_m=0.45,
                                shape='rounded', depth_m=0.0004)
