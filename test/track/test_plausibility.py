"""railvib_ros.track.plausibility: the bounds of config/rail_bounds.yaml hold every preset's
rail and refuse what no track has."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from railvib_ros.errors import ConfigError
from railvib_ros.track.plausibility import load_rail_bounds, RailBounds
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer

BOUNDS = load_rail_bounds()


@pytest.mark.parametrize('name', sorted(load_track_config().presets))
def test_every_preset_is_a_plausible_rail(name):
    preset = load_track_config().preset(name)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')  # the paper's bands beyond the FRA validity
        synthesizer = RailProfileSynthesizer.from_preset(preset)
    count = int(min(10.0, 1000.0 / preset.speed_m_per_s) * preset.sample_rate_hz)
    _, positions, left, right = synthesizer.stream().next_chunk(count)
    assert BOUNDS.problem(positions, np.column_stack([left, right])) == ''


def test_a_height_a_slope_and_a_kink_beyond_the_bounds_are_refused():
    bounds = RailBounds(max_height_m=0.5, max_slope=0.2, max_curvature_per_m=100.0)
    positions = np.arange(10) * 0.02
    flat = np.zeros((10, 2))
    assert bounds.problem(positions, flat) == ''
    assert 'height 1 m' in bounds.problem(positions, flat + 1.0)
    spike = flat.copy()
    spike[5] = 0.01                                 # 10 mm over 20 mm: slope 0.5
    assert 'slope 0.5' in bounds.problem(positions, spike)
    # a V of slopes ±0.15 (within the slope bound): at 20 mm spacing a curvature of 15 1/m, at
    # 2 mm (10 kHz at 20 m/s) 150 1/m
    for spacing_m, refused in ((0.02, False), (0.002, True)):
        at = np.arange(10) * spacing_m
        vee = np.column_stack([np.abs(at - at[5]) * 0.15] * 2)
        assert ('curvature' in bounds.problem(at, vee)) is refused
    # at the chunk's edge: a chunk 0.3 m above the samples before it
    before = np.column_stack([positions[:4] - 0.08, np.zeros((4, 2))])
    assert 'slope' in bounds.problem(positions, flat + 0.3, before)


def test_a_bad_bounds_file_is_one_line(tmp_path):
    path = tmp_path / 'rail_bounds.yaml'
    path.write_text('max_height_m: -1\nmax_slope: 0.2\nmax_curvature_per_m: 100\n')
    with pytest.raises(ConfigError, match='max_height_m: must be > 0'):
        load_rail_bounds(path)
