"""What the model publishes against the physical truth of a smooth rail.

The truth is the steady-state harmonic response of the linear 25-DOF model to a smooth
multi-sine rail (both rails, all 8 wheels through the axle delays), solved in the frequency
domain (:mod:`railvib_ros.model.reference`); the simulator sees only the 1 kHz (or 10 kHz)
samples of the front-axle rail, exactly as a stream gives them. Targets: 1 % RMS for rail
content up to 0.1 × the sample rate, hub modes within 0.5 % of the continuous system's.
"""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.model.reference import hub_ringing_frequencies_hz, smooth_rail_errors


@pytest.mark.parametrize('rate_hz', [1000.0, 10000.0])
def test_defaults_follow_the_smooth_rail_to_0_1_percent(physical, settings, rate_hz):
    # six sines up to 0.1 × the sample rate (1-100 Hz at 1 kHz, 10-1000 Hz at 10 kHz)
    frequencies = rate_hz / 1000.0 * np.array([1.0, 3.0, 7.0, 13.0, 25.0, 60.0, 100.0])
    accel, force = smooth_rail_errors(physical, settings, rate_hz, frequencies)
    assert accel < 1e-3 and force < 1e-3, (accel, force)


def test_defaults_up_to_a_quarter_of_the_sample_rate(physical, settings):
    # 150 and 250 Hz on a 1 kHz stream: the reconstruction is still within 1 %
    accel, force = smooth_rail_errors(physical, settings, 1000.0, [150.0, 250.0])
    assert accel < 1e-2 and force < 1e-2, (accel, force)


def test_the_paper_scheme_is_several_percent_off(physical, vehicle_config):
    # Newmark at 1 ms on a linearly held rail (the paper's): measured, not hidden
    accel, force = smooth_rail_errors(physical, vehicle_config.scheme('paper'), 1000.0,
                                      [1.0, 3.0, 7.0, 13.0, 25.0, 60.0])
    assert accel > 0.02 and force > 0.05, (accel, force)


def test_hub_modes_ring_at_their_true_frequency(physical, settings, vehicle_config):
    # the free ringing after a smooth dip, against the continuous system's eigenvalues
    estimated, true_hz = hub_ringing_frequencies_hz(physical, settings)
    assert 350.0 < true_hz < 400.0
    assert abs(estimated / true_hz - 1.0) < 0.005, (estimated, true_hz)
    # the paper's Newmark at 1 ms rings at 2·atan(ωh/2)/(ωh) of it: the test can tell
    paper, _ = hub_ringing_frequencies_hz(physical, vehicle_config.scheme('paper'))
    assert paper / true_hz == pytest.approx(
        2 * np.arctan(np.pi * true_hz * 1e-3) / (2 * np.pi * true_hz * 1e-3), rel=0.005)


@pytest.mark.parametrize('support', ['jenkins_1974', 'zhai_2004'])
@pytest.mark.parametrize('rate_hz', [1000.0, 10000.0])
def test_track_supports_follow_the_smooth_rail_to_0_1_percent(vehicle_config, settings,
                                                              support, rate_hz):
    # the harmonic response of the vehicle on its track support (the contact force between
    # hub and rail mass), up to 0.1 × the sample rate, as on a rigid track
    params = vehicle_config.preset('physical', track_support=support)
    frequencies = rate_hz / 1000.0 * np.array([1.0, 7.0, 25.0, 60.0, 100.0])
    accel, force = smooth_rail_errors(params, settings, rate_hz, frequencies)
    assert accel < 1e-3 and force < 1e-3, (accel, force)
