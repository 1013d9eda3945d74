"""Rail profile synthesis: spectrum, variance, statistics, streaming, scaling, refusals."""
from __future__ import annotations

import math
import sys
import warnings

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import welch
from scipy.stats import kurtosis, skew

from railvib_ros.errors import BandError, ParameterRangeError
from railvib_ros.track.spectra import per_hz, track_spectrum
from railvib_ros.track.band import Band
from railvib_ros.track.scaling import ScalingMode
from railvib_ros.track.synthesis import (
    RailProfileStream, RailProfileSynthesizer, SpectrumValidityWarning, sample_positions_m)

SPEED = 22.22                                   # m/s, 80 km/h (the metro presets' speed)
FRA_BAND = Band.from_wavelengths_m(1.524, 304.8)  # FRA validity
FRA4 = track_spectrum('fra', fra_class=4)
PAPER = track_spectrum('paper_eq19', a_v_m2_rad_per_m=3.39e-6, omega_c_rad_per_m=0.8245)
PAPER_BAND = Band.from_frequencies_hz(500.0, 1100.0, SPEED)  # paper condition 1


def fra4(seed: int = 0, **kwargs) -> RailProfileSynthesizer:
    return RailProfileSynthesizer(spectrum=FRA4, band=FRA_BAND, seed=seed, **kwargs)


def paper(seed: int = 0, **kwargs) -> RailProfileSynthesizer:
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', SpectrumValidityWarning)
        return RailProfileSynthesizer(spectrum=PAPER, band=PAPER_BAND, seed=seed, **kwargs)


@pytest.fixture(scope='module')
def fra4_long():
    """FRA class 4 sampled at 40 Hz (Nyquist 20 Hz > band top 14.6 Hz) over 222 km."""
    rate = 40.0
    _, left, right = fra4(seed=11).evaluate_uniform(0.0, 400_000, SPEED / rate)
    return rate, left, right


def third_octave_db_errors(signal, rate, psd_function, band, nperseg):
    """dB error of the Welch PSD averaged per third-octave band fully inside the band."""
    freq, psd = welch(signal, fs=rate, nperseg=nperseg)
    low_hz, high_hz = band.frequencies_hz(SPEED)
    ratio = 2.0 ** (1.0 / 6.0)
    errors = []
    for index in range(math.ceil(3 * math.log2(low_hz * ratio)), 1000):
        centre = 2.0 ** (index / 3.0)
        if centre * ratio > high_hz:
            break
        inside = (freq >= centre / ratio) & (freq < centre * ratio)
        target = per_hz(psd_function(2 * math.pi * freq[inside] / SPEED), SPEED)
        errors.append(10 * math.log10(np.mean(psd[inside]) / np.mean(target)))
    return np.asarray(errors)


# -- spectrum and variance ---------------------------------------------------------------------

def test_vertical_psd_within_1p5_db_per_third_octave(fra4_long):
    # Brief: Welch PSD of a long realisation within ±1.5 dB of the target per third octave.
    rate, left, right = fra4_long
    errors = third_octave_db_errors(0.5 * (left + right), rate, FRA4.vertical, FRA_BAND, 8192)
    assert errors.size >= 20          # 0.073-14.6 Hz is 7.6 octaves: ~22 full bands
    assert np.max(np.abs(errors)) < 1.5, errors


def test_left_minus_right_has_the_cross_level_spectrum(fra4_long):
    rate, left, right = fra4_long
    errors = third_octave_db_errors(left - right, rate, FRA4.cross_level, FRA_BAND, 8192)
    assert errors.size >= 20
    assert np.max(np.abs(errors)) < 1.5, errors


def test_paper_band_psd_within_1p5_db():
    rate = 10_000.0
    _, left, right = paper(seed=3).evaluate_uniform(0.0, 200_000, SPEED / rate)
    np.testing.assert_array_equal(left, right)      # eq. 19 has no cross-level
    errors = third_octave_db_errors(left, rate, PAPER.vertical, PAPER_BAND, 4096)
    assert errors.size >= 2
    assert np.max(np.abs(errors)) < 1.5, errors


def test_component_variance_equals_integral_of_spectrum():
    # Bin integrals by 8-point Gauss-Legendre: Σa²/2 = ∫S dΩ over the band (quad, 1e-6).
    synth = fra4()
    vertical = quad(FRA4.vertical, FRA_BAND.low_rad_per_m, FRA_BAND.high_rad_per_m,
                    limit=500, epsrel=1e-10)[0]
    cross = quad(FRA4.cross_level, FRA_BAND.low_rad_per_m, FRA_BAND.high_rad_per_m,
                 limit=500, epsrel=1e-10)[0]
    assert synth.vertical_rms_m ** 2 == pytest.approx(vertical, rel=1e-6)
    assert synth.cross_level_rms_m ** 2 == pytest.approx(cross, rel=1e-6)
    assert synth.rail_rms_m ** 2 == pytest.approx(vertical + cross / 4, rel=1e-6)


def test_realised_variance_within_5_percent_of_integral(fra4_long):
    rate, left, right = fra4_long
    vertical = quad(FRA4.vertical, FRA_BAND.low_rad_per_m, FRA_BAND.high_rad_per_m,
                    limit=500)[0]
    cross = quad(FRA4.cross_level, FRA_BAND.low_rad_per_m, FRA_BAND.high_rad_per_m,
                 limit=500)[0]
    assert np.var(0.5 * (left + right)) == pytest.approx(vertical, rel=0.05)
    assert np.var(left - right) == pytest.approx(cross, rel=0.05)
    assert np.var(left) == pytest.approx(vertical + cross / 4, rel=0.05)


def test_gaussian_marginals():
    # Paper band: correlation length ~ a few cm, so samples 0.5 m apart are ~independent:
    # n = 20000 gives standard errors √(6/n) = 0.017 (skew) and √(24/n) = 0.035 (kurtosis).
    # Tolerance 4 standard errors, plus the finite-M bias of the kurtosis, −1.5·Σa⁴/(Σa²)².
    synth = paper(seed=5)
    x = 0.5 * np.arange(20_000) + 0.123
    left, _ = synth.evaluate(x)
    power = synth.vertical_amplitudes_m ** 2
    bias = -1.5 * np.sum(power ** 2) / np.sum(power) ** 2
    n = x.size
    assert abs(skew(left)) < 4 * math.sqrt(6 / n)
    assert abs(kurtosis(left, fisher=False) - 3.0 - bias) < 4 * math.sqrt(24 / n)


# -- reproducibility and streaming --------------------------------------------------------------

def test_same_seed_same_profile_other_seed_different():
    x = np.linspace(0.0, 2000.0, 5001)
    a_left, a_right = fra4(seed=7).evaluate(x)
    b_left, b_right = fra4(seed=7).evaluate(x)
    np.testing.assert_array_equal(a_left, b_left)
    np.testing.assert_array_equal(a_right, b_right)
    c_left, _ = fra4(seed=8).evaluate(x)
    assert np.max(np.abs(a_left - c_left)) > 0.1 * np.std(a_left)


def test_chunked_equals_one_shot():
    synth, step = paper(seed=1), SPEED / 10_000.0
    start = 12_345.678
    positions, left, right = synth.evaluate_uniform(start, 3000, step)
    stream = RailProfileStream(synth, start_m=start, step_m=step)
    parts = [stream.next_chunk(size) for size in (1, 7, 100, 513, 1000, 1379)]
    assert [part[0] for part in parts] == [0, 1, 8, 108, 621, 1621]
    np.testing.assert_allclose(np.concatenate([p[1] for p in parts]), positions, atol=1e-9)
    np.testing.assert_allclose(np.concatenate([p[2] for p in parts]), left, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.concatenate([p[3] for p in parts]), right, rtol=0, atol=1e-12)


def test_uniform_fast_path_equals_direct_evaluation_at_any_positions():
    synth = fra4(seed=2, fade_in_start_m=5.0, fade_in_length_m=50.0)
    positions, left, right = synth.evaluate_uniform(-3.0, 2500, 0.0222)
    direct_left, direct_right = synth.evaluate(positions)
    np.testing.assert_allclose(direct_left, left, rtol=0, atol=1e-12)
    np.testing.assert_allclose(direct_right, right, rtol=0, atol=1e-12)
    order = np.random.default_rng(0).permutation(positions.size)     # arbitrary order, 2-D
    shuffled_left, _ = synth.evaluate(positions[order].reshape(50, 50))
    np.testing.assert_allclose(shuffled_left.ravel(), left[order], rtol=0, atol=1e-12)


def test_many_starts_in_one_pass_equal_direct_evaluation_at_each():
    # the axles of a vehicle: one pass over the phasor table for all starts (1100 samples:
    # three blocks of the table, the last one partial)
    synth = fra4(seed=4, fade_in_start_m=-20.0, fade_in_length_m=30.0)
    starts = np.array([0.0, -2.5, -15.0, -17.5])
    positions, heights = synth.evaluate_uniform_many(starts, 1100, 0.0222)
    assert positions.shape == (4, 1100) and heights.shape == (4, 1100, 2)
    np.testing.assert_allclose(positions[:, 7], starts + 7 * 0.0222, rtol=0, atol=1e-12)
    direct_left, direct_right = synth.evaluate(positions)
    np.testing.assert_allclose(heights[..., 0], direct_left, rtol=0, atol=1e-12)
    np.testing.assert_allclose(heights[..., 1], direct_right, rtol=0, atol=1e-12)
    assert np.all(heights[positions < -20.0] == 0.0)   # before the fade-in: level rail


@pytest.mark.parametrize('with_finufft', [True, False])
def test_a_long_run_from_many_starts_equals_direct_evaluation(monkeypatch, with_finufft):
    # from 4096 samples on the sums come from a non-uniform FFT (finufft, when installed):
    # the same as the direct sum of the cosines to 1e-12 m (the profile's peak is ~1e-2 m);
    # without finufft the phasor table gives them
    if with_finufft:
        pytest.importorskip('finufft', reason='finufft not installed (optional)')
    else:
        monkeypatch.setitem(sys.modules, 'finufft', None)    # import finufft fails
    synth = fra4(seed=5, fade_in_start_m=-20.0, fade_in_length_m=30.0)
    starts = np.array([3.0, 0.5, -15.0, -17.5])
    positions, heights = synth.evaluate_uniform_many(starts, 5001, 0.0222)
    direct_left, direct_right = synth.evaluate(positions)
    np.testing.assert_allclose(heights[..., 0], direct_left, rtol=0, atol=1e-12)
    np.testing.assert_allclose(heights[..., 1], direct_right, rtol=0, atol=1e-12)
    assert np.abs(direct_left).max() > 1e-3


def test_far_apart_stretches_are_decorrelated():
    # Correlation of two stretches D apart is Σp_k cos(Ω_k D)/Σp_k for incoherent lines:
    # standard deviation 1/√(2·M_eff), M_eff = (Σp)²/Σp²; bound 5 standard deviations.
    synth = paper(seed=9)
    power = synth.vertical_amplitudes_m ** 2
    bound = 5.0 / math.sqrt(2.0 * np.sum(power) ** 2 / np.sum(power ** 2))
    x = np.arange(4000) * 0.002
    base, _ = synth.evaluate(x)
    for distance_m in (10.0, 1.0e3, 1.0e5, 3.0e6):
        other, _ = synth.evaluate(x + distance_m)
        assert abs(np.corrcoef(base, other)[0, 1]) < bound


def test_sample_positions_follow_integer_grid():
    x = sample_positions_m(100.0, 5, 20.0, 1000.0)
    np.testing.assert_allclose(x, 100.0 + 0.02 * np.arange(5), rtol=0, atol=1e-12)
    assert sample_positions_m(0.0, 0, 20.0, 1000.0).size == 0


# -- scaling and fade-in ------------------------------------------------------------------------

def test_rms_scaling_sets_the_expected_rail_rms():
    synth = fra4(scaling=ScalingMode.RMS, scaling_target_m=1.0e-3)
    assert synth.rail_rms_m == pytest.approx(1.0e-3, rel=1e-12)
    # and the profile has it: the RMS of each rail over 10 km (33 of the longest 304.8 m
    # wavelengths) is the target to a few per cent
    along = np.arange(0.0, 10_000.0, 0.5)
    left, right = synth.evaluate(along)
    for rail in (left, right):
        assert np.sqrt(np.mean(rail ** 2)) == pytest.approx(1.0e-3, rel=0.05)
    unscaled = fra4()
    x = np.linspace(0.0, 500.0, 1001)
    np.testing.assert_allclose(synth.evaluate(x)[0],
                               unscaled.evaluate(x)[0] * synth.scale_factor, rtol=1e-12)


def test_peak_scaling_matches_the_mean_realised_peak():
    # Expected largest peak over 100 m = 0.2 mm (paper condition 1). The realised maximum of
    # one 100 m stretch scatters by ~8 % (Gumbel: σ·π/√6/√(2 ln N)); the mean of 12 stretches
    # by ~2.5 %: tolerance 10 %.
    rate, length_m = 10_000.0, 100.0
    synth = paper(seed=4, scaling='peak', scaling_target_m=2.0e-4,
                  peak_reference_length_m=length_m)
    assert synth.expected_peak_m(length_m) == pytest.approx(2.0e-4, rel=1e-12)
    count = int(length_m / SPEED * rate)
    peaks = [np.max(synth.evaluate_uniform(k * 1000.0, count, SPEED / rate)[1])
             for k in range(12)]
    assert np.mean(peaks) == pytest.approx(2.0e-4, rel=0.10)


def test_fade_in_starts_at_exactly_zero():
    synth = fra4(seed=3, fade_in_start_m=10.0, fade_in_length_m=50.0)
    plain = fra4(seed=3)
    x = np.array([-5.0, 0.0, 10.0, 35.0, 60.0, 100.0])
    left, right = synth.evaluate(x)
    assert left[0] == left[1] == left[2] == 0.0 and right[2] == 0.0
    plain_left, _ = plain.evaluate(x)
    assert left[3] == pytest.approx(0.5 * plain_left[3], rel=1e-12)   # half-way: weight 1/2
    np.testing.assert_allclose(left[4:], plain_left[4:], rtol=1e-12)


# -- refusals and warnings ------------------------------------------------------------------------

def test_band_above_nyquist_is_refused_with_what_would_work():
    with pytest.raises(BandError, match=r'1100 Hz .* Nyquist frequency 500 Hz .* above 2200 Hz'):
        paper(speed_m_per_s=SPEED, sample_rate_hz=1000.0)
    paper(speed_m_per_s=SPEED, sample_rate_hz=10_000.0)   # 10 kHz (sub-steps) works


@pytest.mark.parametrize('kwargs, text', [
    ({'speed_m_per_s': 0.0, 'sample_rate_hz': 1000.0}, 'speed_m_per_s'),
    ({'speed_m_per_s': SPEED, 'sample_rate_hz': -1.0}, 'sample_rate_hz'),
    ({'speed_m_per_s': SPEED}, 'both speed_m_per_s and sample_rate_hz'),
    ({'seed': -1}, 'seed'),
    ({'component_count': 0}, 'component_count'),
    ({'scaling': 'loud'}, 'scaling'),
    ({'scaling': 'rms'}, 'needs scaling_target_m'),
    ({'scaling': 'peak', 'scaling_target_m': 1e-3}, 'needs peak_reference_length_m'),
    ({'scaling': 'peak', 'scaling_target_m': 1e-3, 'peak_reference_length_m': 1.0},
     'at least 10 zero up-crossings'),
    ({'fade_in_length_m': -1.0}, 'fade_in_length_m'),
])
def test_bad_parameters_are_refused(kwargs, text):
    arguments = {'seed': 0, **kwargs}
    with pytest.raises(ParameterRangeError, match=text):
        RailProfileSynthesizer(spectrum=FRA4, band=FRA_BAND, **arguments)


def test_speed_and_rate_refused_in_helpers():
    with pytest.raises(ParameterRangeError, match='speed_m_per_s'):
        sample_positions_m(0.0, 10, 0.0, 1000.0)
    with pytest.raises(ParameterRangeError, match='rate_hz'):
        sample_positions_m(0.0, 10, 20.0, 0.0)
    with pytest.raises(ParameterRangeError, match='step_m'):
        fra4().evaluate_uniform(0.0, 10, 0.0)
    with pytest.raises(ParameterRangeError, match='finite'):
        fra4().evaluate([0.0, float('inf')])


def test_band_outside_validity_warns_and_inside_does_not():
    with pytest.warns(SpectrumValidityWarning, match='outside the 1.524-304.8 m'):
        RailProfileSynthesizer(spectrum=PAPER, band=PAPER_BAND, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter('error', SpectrumValidityWarning)
        fra4()
