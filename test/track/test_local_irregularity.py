"""What rail defects and wheel flats share: the cosine dip, the position check, the text form."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.errors import ParameterRangeError
from railvib_ros.track.local_irregularity import cosine_dip, finite_number, text_values


def test_the_cosine_dip_falls_to_its_depth_half_way_and_is_zero_outside():
    # −(d/2)(1 − cos 2πs/L): 0 at both ends, −d/2 at a quarter, −d at the middle
    s = np.array([-0.01, 0.0, 0.25, 0.5, 0.75, 1.0, 1.01])
    np.testing.assert_allclose(cosine_dip(s, 2e-3, 1.0), [0, 0, -1e-3, -2e-3, -1e-3, 0, 0],
                               rtol=1e-12, atol=1e-18)


def test_text_values_are_numbers_but_the_named_words():
    head, values = text_values('dip position_m=3 depth_m=1e-3 rail=left', words=('rail',))
    assert (head, values) == ('dip', {'position_m': 3.0, 'depth_m': 1e-3, 'rail': 'left'})
    assert text_values('', words=()) == ('', {})
    with pytest.raises(ParameterRangeError, match="expected key=value, got 'position_m'"):
        text_values('dip position_m 3', words=())
    with pytest.raises(ParameterRangeError, match='rail must be a number'):
        text_values('dip rail=left', words=())


@pytest.mark.parametrize('value', [True, float('nan'), float('-inf'), '1.0', None])
def test_a_position_must_be_a_finite_number(value):
    with pytest.raises(ParameterRangeError, match='start_m must be a finite number'):
        finite_number('start_m', value)


def test_a_finite_position_of_any_sign_is_a_float():
    assert finite_number('start_m', -2) == -2.0 and isinstance(finite_number('x', 1), float)
