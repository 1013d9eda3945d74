"""Amplitude scaling: Davenport's peak factor against the distribution it approximates."""
from __future__ import annotations

import math

import pytest
import scipy.integrate

from railvib_ros.errors import ParameterRangeError
from railvib_ros.track.scaling import EULER_GAMMA, expected_peak_factor


@pytest.mark.parametrize('upcrossings', [1e3, 1e6, 1e9])
def test_expected_peak_factor_approaches_the_mean_of_the_largest_peak(upcrossings):
    # Davenport (1964): with N independent up-crossings the largest peak η (in σ) has
    # P(max < η) = exp(−N·e^(−η²/2)), so E[max] = ∫0^∞ 1 − exp(−N·e^(−η²/2)) dη (the negative
    # side carries e^(−N)). The formula is that mean's expansion to the γ term; what it omits
    # is the next term, −(π²/12 + γ²/2)/√(2 ln N)³, so it lies above the mean by less than that
    mean = scipy.integrate.quad(lambda eta: -math.expm1(-upcrossings * math.exp(-eta ** 2 / 2)),
                                0.0, 60.0, limit=200)[0]
    root = math.sqrt(2.0 * math.log(upcrossings))
    next_term = (math.pi ** 2 / 12 + EULER_GAMMA ** 2 / 2) / root ** 3
    assert 0.0 < expected_peak_factor(upcrossings) - mean < next_term


def test_euler_gamma_is_the_limit_of_harmonic_minus_log():
    # γ = lim H_n − ln n; H_n − ln n − 1/(2n) + 1/(12n²) is within 1/(120n⁴) of it
    n = 100
    harmonic = math.fsum(1.0 / k for k in range(1, n + 1))
    estimate = harmonic - math.log(n) - 1 / (2 * n) + 1 / (12 * n ** 2)
    assert EULER_GAMMA == pytest.approx(estimate, rel=0, abs=1 / (120 * n ** 4))


@pytest.mark.parametrize('upcrossings', [9.9, float('nan'), float('inf')])
def test_too_few_upcrossings_are_refused(upcrossings):
    with pytest.raises(ParameterRangeError, match='at least 10 zero up-crossings'):
        expected_peak_factor(upcrossings)
