"""Bands of spatial frequency: conversions, refusals and the Nyquist check."""
from __future__ import annotations

import math

import pytest

from railvib_ros.errors import BandError, ParameterRangeError
from railvib_ros.track.band import Band, check_nyquist

SPEED = 22.22                                   # m/s, 80 km/h (the metro presets' speed)


def test_wavelengths_and_frequencies_are_those_seen_at_the_speed():
    # a wavelength λ passes at f = v/λ; Ω = 2π/λ
    band = Band.from_wavelengths_m(1.524, 304.8)
    assert band.low_rad_per_m == pytest.approx(2 * math.pi / 304.8, rel=1e-15)
    assert band.wavelengths_m == pytest.approx((1.524, 304.8), rel=1e-15)
    expected_hz = (SPEED / 304.8, SPEED / 1.524)
    assert band.frequencies_hz(SPEED) == pytest.approx(expected_hz, rel=1e-15)
    again = Band.from_frequencies_hz(SPEED / 304.8, SPEED / 1.524, SPEED)
    assert again.wavelengths_m == pytest.approx((1.524, 304.8), rel=1e-14)


def test_a_band_at_the_nyquist_frequency_is_refused_and_just_below_it_is_not():
    check_nyquist(Band.from_frequencies_hz(100.0, 499.0, SPEED), SPEED, 1000.0)
    with pytest.raises(BandError, match=r'500 Hz .* Nyquist frequency 500 Hz .* above 1000 Hz'):
        check_nyquist(Band.from_frequencies_hz(100.0, 500.0, SPEED), SPEED, 1000.0)
    with pytest.raises(ParameterRangeError, match='sample_rate_hz'):
        check_nyquist(Band.from_frequencies_hz(100.0, 400.0, SPEED), SPEED, 0.0)


@pytest.mark.parametrize('make', [
    lambda: Band.from_wavelengths_m(10.0, 10.0),
    lambda: Band.from_wavelengths_m(300.0, 1.5),
    lambda: Band.from_wavelengths_m(0.0, 1.5),
    lambda: Band.from_frequencies_hz(1100.0, 500.0, SPEED),
    lambda: Band.from_frequencies_hz(-1.0, 500.0, SPEED),
    lambda: Band(2.0, 1.0),
    lambda: Band(float('nan'), 1.0),
])
def test_empty_inverted_or_invalid_band_is_refused(make):
    with pytest.raises(BandError) as info:
        make()
    assert '\n' not in str(info.value)
