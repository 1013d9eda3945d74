"""Local rail and wheel defects (railvib_ros.track.defects) against their defining formulas."""
from __future__ import annotations

import math

import numpy as np
import pytest

from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.track.defects import (
    defect_from_mapping, defect_from_text, DippedJoint, IsolatedDip, rail_defect_heights,
    WheelFlat, wheel_flat_from_text, wheel_flat_heights)
from railvib_ros.track.presets import load_track_config


def test_dipped_joint_is_a_v_of_the_total_angle():
    # Jenkins et al. (1974): each rail end dips at α = (total angle 2α)/2 towards the joint
    joint = DippedJoint(position_m=10.0, total_angle_rad=0.01, length_m=2.0)
    x = np.array([8.9, 9.0, 9.5, 10.0, 10.5, 11.0, 11.1])
    np.testing.assert_allclose(joint.heights(x), [0, 0, -0.0025, -0.005, -0.0025, 0, 0],
                               atol=1e-15)
    assert joint.depth_m == pytest.approx(0.005)
    slope = np.diff(joint.heights(np.array([9.2, 9.3])))[0] / 0.1
    assert slope == pytest.approx(-0.005)       # α, falling towards the joint


def test_isolated_dip_is_a_cosine_of_its_depth_and_length():
    dip = IsolatedDip(position_m=5.0, depth_m=1e-3, length_m=0.2, rail='left')
    np.testing.assert_allclose(dip.heights(np.array([4.9, 5.0, 5.05, 5.1, 5.2, 5.3])),
                               [0, 0, -0.5e-3, -1e-3, 0, 0], atol=1e-15)
    left, right = rail_defect_heights([dip], np.array([5.1]))
    assert left[0] == pytest.approx(-1e-3) and right[0] == 0.0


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


def test_text_and_mapping_forms_give_the_same_defect():
    text = defect_from_text('dipped_joint position_m=120 total_angle_rad=0.01 length_m=2')
    mapping = defect_from_mapping({'kind': 'dipped_joint', 'position_m': 120,
                                   'total_angle_rad': 0.01, 'length_m': 2})
    assert text == mapping == DippedJoint(120.0, 0.01, 2.0)
    assert defect_from_text('dip position_m=3 depth_m=0.001 length_m=0.1 rail=right').rail \
        == 'right'


@pytest.mark.parametrize('text, reason', [
    ('crack position_m=1', 'kind must be one of dipped_joint, dip'),
    ('dip position_m=3 depth_m=0.001', "missing 1 required positional argument: 'length_m'"),
    ('dip position_m=3 depth_m=-1 length_m=1', 'depth_m must be a finite number > 0'),
    ('dipped_joint position_m=1 total_angle_rad=0.5 length_m=1', 'not a small angle'),
    ('dip position_m=3 depth_m=1e-3 length_m=1 rail=middle', 'rail must be one of'),
    ('dip position_m 3', 'expected key=value'),
    ('dip position_m=x depth_m=1e-3 length_m=1', 'position_m must be a number')])
def test_a_bad_defect_is_refused_with_the_reason(text, reason):
    with pytest.raises(ParameterRangeError, match=reason.replace('(', r'\(').replace(')', r'\)')):
        defect_from_text(text)


def test_a_preset_with_a_bad_defect_is_one_line_naming_it(tmp_path):
    source = load_track_config().source.read_text()
    bad = source.replace('total_angle_rad: 0.004', 'total_angle_rad: -0.004')
    path = tmp_path / 'track.yaml'
    path.write_text(bad)
    with pytest.raises(ConfigError) as caught:
        load_track_config(path)
    message = str(caught.value)
    assert 'paper_v_defect_2: defects[0]: total_angle_rad must be' in message
    assert '\n' not in message


def test_the_generator_streams_the_defect_on_the_smooth_rail():
    preset = load_track_config().preset('paper_v_defect_2')
    from railvib_ros.track.synthesis import RailProfileSynthesizer

    stream = RailProfileSynthesizer.from_preset(preset).stream()
    first, positions, left, right = stream.next_chunk(300_000)
    assert np.all(left == right)
    (joint,) = preset.defects
    np.testing.assert_allclose(left, joint.heights(positions), rtol=0, atol=1e-15)
    assert left.min() == pytest.approx(-joint.depth_m, rel=1e-3)
