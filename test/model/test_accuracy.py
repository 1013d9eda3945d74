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

from railvib_ros.model.reference import ringing_frequencies_hz, smooth_rail_errors
from railvib_ros.model.simulator import VehicleSimulator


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


def test_hub_modes_ring_at_their_true_frequency(physical, settings):
    # a smooth 20 ms dip under one wheel, then a level rail: the hub rings freely; its
    # frequency from the 1 kHz output against the damped hub-on-contact frequency of the
    # continuous state matrix (eigenvalues, no time stepping)
    samples = np.zeros((400, 8))
    dip = 0.5 * (1 - np.cos(2 * np.pi * np.arange(21) / 20))
    samples[100:121, 0] = -1e-5 * dip
    simulator = VehicleSimulator(params=physical, settings=settings)
    result = simulator.run(samples)
    ringing = result.hub_acceleration_m_per_s2[140:240, 0]
    estimated = ringing_frequencies_hz(ringing, settings.output_step_s, order=16)
    matrices = simulator.matrices
    n = matrices.mass.shape[0]
    inverse_mass = 1.0 / np.diag(matrices.mass)
    state_matrix = np.block([[np.zeros((n, n)), np.eye(n)],
                             [-inverse_mass[:, None] * matrices.stiffness,
                              -inverse_mass[:, None] * matrices.damping]])
    eigenvalues = np.linalg.eigvals(state_matrix)
    hub_poles = eigenvalues[np.abs(eigenvalues.imag) / (2 * np.pi) > 300.0]
    true_hz = np.abs(hub_poles.imag).max() / (2 * np.pi)
    assert 350.0 < true_hz < 400.0
    nearest = estimated[np.argmin(np.abs(estimated - true_hz))]
    assert abs(nearest / true_hz - 1.0) < 0.005, (nearest, true_hz)
