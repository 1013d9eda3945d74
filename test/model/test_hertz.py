"""Nonlinear Hertz contact against an independent implicit integration of the same system.

The reference is scipy's Radau (rtol 1e-9, analytic Jacobian) on the nonlinear 25-DOF ODE
with the same continuous rail (:func:`railvib_ros.model.reference.hertz_reference`). Targets:
contact force within 2 % of the static load P0, hub accelerations within 1 % RMS, through loss
of contact and impact.
"""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.reference import dip_wheel_samples, errors_against, hertz_reference
from railvib_ros.model.simulator import VehicleSimulator


@pytest.mark.parametrize('depth_m, loses_contact', [(2e-3, True), (0.4e-3, False)])
def test_dip_against_an_implicit_ode_solver(physical, hertz_settings, depth_m, loses_contact):
    steps = 130                               # the front axle's impact and bounces
    wheels = dip_wheel_samples(physical, kernel(hertz_settings.rail_reconstruction), depth_m,
                               steps)
    simulator = VehicleSimulator(params=physical, settings=hertz_settings)
    simulator.start_on_rail(wheels[0])
    result = simulator.run(wheels[1:])
    accel, force = hertz_reference(simulator.matrices, kernel(
        hertz_settings.rail_reconstruction), wheels, hertz_settings.output_step_s)
    compared = slice(0, steps - 10)           # the run's end continues the rail: not compared
    static = simulator.matrices.contact.static_load_n
    force_error, accel_error = errors_against(result, accel, force, compared=compared,
                                              static_load_n=static)
    assert force_error < 0.02 and accel_error < 0.01, (force_error, accel_error)
    lost_steps = result.contact_lost[compared].sum(axis=0)
    reference_lost = (force[compared] <= 0.0).sum(axis=0)
    assert np.all(np.abs(lost_steps - reference_lost) <= 1), (lost_steps, reference_lost)
    assert bool(lost_steps.any()) == loses_contact
    if loses_contact:
        assert force.max() > 5 * static      # an impact, not a ripple


def test_a_dip_fed_at_the_sub_step_rate_is_the_continuous_dip(physical, vehicle_config):
    # the impact the live graph can carry: the 2 mm dip (contact loss, ~7.6 P0 at re-contact)
    # fed 10 samples a step (input_samples_per_step = substeps = 10) against Radau on the
    # continuous dip (no samples): measured 0.09 % of P0, hub RMS 0.02 %; fed 1 sample a step
    # the same dip is 3.4 P0 and 45 % off (the flag: test_follower.py)
    from railvib_ros.model.reference import CosineDip

    dip, steps, per_step = CosineDip(2e-3), 200, 10
    settings = vehicle_config.settings(scheme='hertz', substeps=per_step)
    rail = kernel(settings.rail_reconstruction)
    wheels = dip_wheel_samples(physical, rail, dip.depth_m, steps * per_step,
                               step_s=settings.output_step_s / per_step)
    simulator = VehicleSimulator(params=physical, settings=settings,
                                 input_samples_per_step=per_step)
    simulator.start_on_rail(wheels[0])
    result = simulator.run(wheels[1:].reshape(steps, per_step, -1))
    accel, force = hertz_reference(simulator.matrices, rail, wheels[::per_step],
                                   settings.output_step_s,
                                   rail_m=dip.wheel_heights_m(physical))
    compared = slice(0, steps - 10)
    static = simulator.matrices.contact.static_load_n
    force_error, accel_error = errors_against(result, accel, force, compared=compared,
                                              static_load_n=static)
    # the bound is 2 % of P0; held at 0.5 % so that a 5x regression shows
    assert force_error < 0.005 and accel_error < 0.002, (force_error, accel_error)
    assert result.contact_lost[compared].any() and force.max() > 7 * static
