"""The compiled model: the floor map and the rows of the linear output matrix."""
from __future__ import annotations

import dataclasses

import numpy as np

from railvib_ros.model.assembly import DOF_COUNT, DOF_INDEX, HUB_DOFS
from railvib_ros.model.compiled import compile_model, floor_point_map, output_layout
from railvib_ros.model.parameters import ContactModel
from railvib_ros.model.reconstruction import kernel


def test_the_floor_points_move_with_bounce_and_pitch_of_the_rigid_car(physical):
    rows = floor_point_map(physical)
    x = physical.bogie_half_spacing_m
    expected = np.zeros_like(rows)
    expected[:, DOF_INDEX['car_bounce']] = 1.0
    expected[:, DOF_INDEX['car_pitch']] = [x, 0.0, -x]
    np.testing.assert_array_equal(rows, expected)


def test_a_linear_step_from_rest_on_a_raised_rail_pushes_the_wheels_up(physical, settings):
    # at rest at 0 on a rail raised to 1 mm: the force rows are k_H·(r_end − z_hub) = k_H·1 mm
    # and the state rows lift the hubs; the layout names the rows
    reconstruction = kernel(settings.rail_reconstruction)
    model = compile_model(physical, settings, reconstruction, 1)
    assert model.hertz is None and model.output_matrix is not None
    layout = output_layout(DOF_COUNT)
    window = reconstruction.window
    outputs = model.output_matrix @ np.r_[np.zeros(3 * DOF_COUNT), np.full(8 * window, 1e-3)]
    np.testing.assert_allclose(outputs[layout.end_rail], 1e-3, rtol=1e-12)
    k_h = model.matrices.contact.tangent_stiffness_n_per_m
    hub = outputs[layout.state][HUB_DOFS]
    np.testing.assert_allclose(outputs[layout.force], k_h * (1e-3 - hub), rtol=1e-9)
    assert np.all(hub > 0) and outputs[layout.hub_accel].shape == (8,)   # lifted


def test_hertz_contact_compiles_its_stepper(physical, settings):
    hertz = dataclasses.replace(settings, contact_model=ContactModel.HERTZ)
    model = compile_model(physical, hertz, kernel(settings.rail_reconstruction), 1)
    assert model.output_matrix is None and model.hertz is not None
