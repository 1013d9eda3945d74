"""Track spectra: formulas, unit conversions, constants and refusals."""
from __future__ import annotations

import math

import numpy as np
import pytest

from railvib_ros.errors import ParameterRangeError
from railvib_ros.track.spectra import (
    FRA_CLASSES, SpectrumName, fra_alignment, fra_cross_level, fra_vertical, german_cross_level,
    german_vertical, paper_eq19_vertical, parse_spectrum_name, per_hz, track_spectrum)

OMEGA = np.array([0.05, 0.3, 0.8245, 2.0, 4.0])


def test_fra_vertical_matches_formula_in_m2():
    # Hamid & Yang (1981, Transp. Res. Record 838), as tabulated in Zhai, Vehicle-Track
    # Coupled Dynamics (2020): S_v = k·A_v·Ω_c²/(Ω²(Ω²+Ω_c²)) in cm²/(rad/m); class 4
    # A_v = 0.5376 cm²·rad/m, Ω_c = 0.8245 rad/m, k = 0.25.
    expected_cm2 = 0.25 * 0.5376 * 0.8245 ** 2 / (OMEGA ** 2 * (OMEGA ** 2 + 0.8245 ** 2))
    np.testing.assert_allclose(fra_vertical(OMEGA, 4), expected_cm2 * 1e-4, rtol=1e-12)


def test_fra_alignment_and_cross_level_match_formulas():
    # Class 1: A_a = 3.3634, Ω_s = 0.6046 (the same table; also in public code).
    oc2 = 0.8245 ** 2
    align = 0.25 * 3.3634 * oc2 / (OMEGA ** 2 * (OMEGA ** 2 + oc2)) * 1e-4
    cross = 4 * 0.25 * 1.2107 * oc2 / ((OMEGA ** 2 + oc2) * (OMEGA ** 2 + 0.6046 ** 2)) * 1e-4
    np.testing.assert_allclose(fra_alignment(OMEGA, 1), align, rtol=1e-12)
    np.testing.assert_allclose(fra_cross_level(OMEGA, 1), cross, rtol=1e-12)


def test_fra_table_is_the_design_table():
    table = {1: (1.2107, 3.3634, 0.6046), 2: (1.0181, 1.2107, 0.9308),
             3: (0.6816, 0.4128, 0.8520), 4: (0.5376, 0.3027, 1.1312),
             5: (0.2095, 0.0762, 0.8209), 6: (0.0339, 0.0339, 0.4380)}
    for track_class, (a_v, a_a, omega_s) in table.items():
        coeff = FRA_CLASSES[track_class]
        assert (coeff.a_v_cm2_rad_per_m, coeff.a_a_cm2_rad_per_m,
                coeff.omega_s_rad_per_m) == (a_v, a_a, omega_s)


def test_fra_classes_get_smoother_from_1_to_6():
    levels = [float(fra_vertical(1.0, c)) for c in range(1, 7)]
    assert levels == sorted(levels, reverse=True)


def test_german_vertical_and_cross_level():
    # A_v low 4.032e-7 m²·rad/m, Ω_c 0.8246, Ω_r 0.0206, Ω_s 0.438, b 0.75 (public codes).
    oc2, or2, os2 = 0.8246 ** 2, 0.0206 ** 2, 0.438 ** 2
    vertical = 4.032e-7 * oc2 / ((OMEGA ** 2 + or2) * (OMEGA ** 2 + oc2))
    angle = 4.032e-7 / 0.75 ** 2 * oc2 * OMEGA ** 2 / (
        (OMEGA ** 2 + or2) * (OMEGA ** 2 + oc2) * (OMEGA ** 2 + os2))
    np.testing.assert_allclose(german_vertical(OMEGA, 'low'), vertical, rtol=1e-12)
    np.testing.assert_allclose(german_cross_level(OMEGA, 'low'), 1.5 ** 2 * angle, rtol=1e-12)
    np.testing.assert_allclose(german_vertical(OMEGA, 'high') / german_vertical(OMEGA, 'low'),
                               1.080e-6 / 4.032e-7, rtol=1e-12)


def test_paper_eq19_with_fra_class_6_coefficients_is_fra_class_6():
    np.testing.assert_allclose(
        paper_eq19_vertical(OMEGA, a_v_m2_rad_per_m=0.0339e-4, omega_c_rad_per_m=0.8245),
        fra_vertical(OMEGA, 6), rtol=1e-12)


def test_per_hz_conversion():
    # Ω = 2πf/v → S(f) = S(Ω)·2π/v; 1.0 m²/(rad/m) at 10 m/s = 2π/10 m²/Hz.
    assert float(per_hz(1.0, 10.0)) == pytest.approx(2 * math.pi / 10)


@pytest.mark.parametrize('name, options, vertical, cross_level', [
    ('fra', {'fra_class': 3}, lambda omega: fra_vertical(omega, 3),
     lambda omega: fra_cross_level(omega, 3)),
    (SpectrumName.GERMAN_LOW, {}, lambda omega: german_vertical(omega, 'low'),
     lambda omega: german_cross_level(omega, 'low')),
    (SpectrumName.GERMAN_HIGH, {}, lambda omega: german_vertical(omega, 'high'),
     lambda omega: german_cross_level(omega, 'high')),
    ('paper_eq19', {'a_v_m2_rad_per_m': 1e-6, 'omega_c_rad_per_m': 0.8},
     lambda omega: paper_eq19_vertical(omega, a_v_m2_rad_per_m=1e-6, omega_c_rad_per_m=0.8),
     None),
    ('smooth', {}, lambda omega: np.zeros_like(omega), None),
])
def test_track_spectrum_builds_each_name_from_its_formulas(name, options, vertical,
                                                           cross_level):
    spectrum = track_spectrum(name, **options)
    np.testing.assert_array_equal(spectrum.vertical(OMEGA), vertical(OMEGA))
    if cross_level is None:
        assert spectrum.cross_level is None
    else:
        assert spectrum.cross_level is not None
        np.testing.assert_array_equal(spectrum.cross_level(OMEGA), cross_level(OMEGA))


def test_fra_forms_are_valid_over_5_to_1000_feet():
    # the FRA spectra and the paper's eq. 19 (of the FRA form): 5-1000 ft, 0.3048 m a foot
    paper = track_spectrum('paper_eq19', a_v_m2_rad_per_m=1e-6, omega_c_rad_per_m=0.8)
    for spectrum in (track_spectrum('fra', fra_class=3), paper):
        assert spectrum.valid_wavelength_m == pytest.approx((5 * 0.3048, 1000 * 0.3048),
                                                            rel=1e-15)


@pytest.mark.parametrize('call, text', [
    (lambda: parse_spectrum_name('chinese'), "unknown spectrum 'chinese'"),
    (lambda: track_spectrum('nope'), 'known: fra, german_low'),
    (lambda: fra_vertical(1.0, 7), 'class must be an integer 1-6'),
    (lambda: track_spectrum('fra'), 'needs fra_class'),
    (lambda: track_spectrum('paper_eq19', a_v_m2_rad_per_m=1e-6), 'needs a_v'),
    (lambda: fra_vertical([1.0, 0.0], 4), 'must be finite and > 0'),
    (lambda: german_vertical(1.0, 'medium'), "'low' or 'high'"),
    (lambda: paper_eq19_vertical(1.0, a_v_m2_rad_per_m=-1.0, omega_c_rad_per_m=0.8), 'a_v'),
    (lambda: per_hz(1.0, 0.0), 'speed'),
])
def test_refusals_are_one_line(call, text):
    with pytest.raises(ParameterRangeError, match=text) as info:
        call()
    assert '\n' not in str(info.value)
