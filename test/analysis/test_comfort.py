"""Ride comfort: the weightings at published reference points, and indices of pure tones."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.analysis.comfort import (
    comfort_metrics, iso2631_awk, iso2631_wk_response, sperling_single,
    sperling_vertical_correction, sperling_wz)

STEP_S = 1e-3

# ISO 2631-1:1997 Table 3, Wk weighting factors (×1000 in the standard) at nominal
# one-third-octave frequencies.
ISO_WK_TABLE = {0.5: 0.418, 1.0: 0.482, 2.0: 0.531, 4.0: 0.967, 8.0: 1.036, 16.0: 0.768,
                31.5: 0.405, 63.0: 0.186}


@pytest.mark.parametrize('frequency_hz, factor', sorted(ISO_WK_TABLE.items()))
def test_wk_matches_the_standard_table(frequency_hz: float, factor: float) -> None:
    assert abs(iso2631_wk_response(frequency_hz)) == pytest.approx(factor, rel=0.01)


def test_wk_weighted_rms_of_a_tone() -> None:
    t = np.arange(10000) * STEP_S           # 10 s: a whole number of periods of 4 Hz
    a = 0.2 * np.sin(2 * np.pi * 4.0 * t)
    assert iso2631_awk(a, step_s=STEP_S)[0] == pytest.approx(0.967 * 0.2 / np.sqrt(2), rel=0.01)


@pytest.mark.parametrize('count', [10000, 9999])
def test_wk_weighted_rms_of_tones_on_the_bins_is_exact(count: int) -> None:
    # tones that fit the record whole pass the circular weighting as they would pass the
    # filter in steady state: RMS² = Σ (A·|H(f)|)²/2; the Nyquist tone (−1)ⁿ·A, sampled in
    # phase, comes out as A·Re H(fs/2)·(−1)ⁿ (ISO 2631-1:1997 Annex A weighting)
    n = np.arange(count)
    tones = [(0.2, 40), (0.05, 1234)]
    a = sum(amplitude * np.sin(2 * np.pi * k * n / count) for amplitude, k in tones)
    power = sum((amplitude * abs(iso2631_wk_response(k / (count * STEP_S)))) ** 2 / 2
                for amplitude, k in tones)
    if count % 2 == 0:
        a = a + 0.1 * (-1.0) ** n
        power += (0.1 * iso2631_wk_response(0.5 / STEP_S).real) ** 2
    assert iso2631_awk(a, step_s=STEP_S)[0] == pytest.approx(np.sqrt(power), rel=1e-9)
    metrics = comfort_metrics(np.column_stack([a, 2 * a]), step_s=STEP_S)
    np.testing.assert_allclose(metrics['iso2631_awk_m_per_s2'],
                               np.sqrt(power) * np.array([1.0, 2.0]), rtol=1e-9)


def test_sperling_correction_reference_points() -> None:
    # F(f) = 0.325 f² (0.5-5.9 Hz), 400/f² (5.9-20 Hz), 1 above 20 Hz.
    values = sperling_vertical_correction(np.array([1.0, 5.0, 10.0, 20.0, 30.0]))
    np.testing.assert_allclose(values, [0.325, 8.125, 4.0, 1.0, 1.0])
    assert sperling_vertical_correction(0.2) == 0.0


def test_sperling_of_a_single_tone() -> None:
    # 10 cm/s² at 10 Hz: W = 0.896·(10³·4/10)^0.1 = 0.896·400^0.1 = 1.6313.
    expected = 0.896 * 400.0 ** 0.1
    assert sperling_single(0.1, 10.0) == pytest.approx(expected, rel=1e-12)
    t = np.arange(5000) * STEP_S             # 5 s, 10 Hz falls on an FFT bin
    wz = sperling_wz(0.1 * np.sin(2 * np.pi * 10.0 * t), step_s=STEP_S)
    assert wz[0] == pytest.approx(expected, rel=1e-6)


def test_sperling_combines_tones_by_tenth_power() -> None:
    t = np.arange(5000) * STEP_S
    a = 0.1 * np.sin(2 * np.pi * 10.0 * t) + 0.05 * np.sin(2 * np.pi * 3.0 * t)
    expected = (sperling_single(0.1, 10.0) ** 10 + sperling_single(0.05, 3.0) ** 10) ** 0.1
    assert sperling_wz(a, step_s=STEP_S)[0] == pytest.approx(expected, rel=1e-6)
