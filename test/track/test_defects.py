"""Local rail defects (railvib_ros.track.defects) against their defining formulas."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.track.defects import (
    defect_from_mapping, defect_from_text, DippedJoint, IsolatedDip, rail_defect_heights)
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
