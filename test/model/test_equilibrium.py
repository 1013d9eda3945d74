"""Rest on a rail and the accelerations of a motion, against the equations solved directly."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.errors import ConvergenceError
from railvib_ros.model.assembly import assemble
from railvib_ros.model.equilibrium import contact_force_n, equilibrium_acceleration, rest_on_rail
from railvib_ros.model.parameters import ContactModel

RAIL = np.array([1e-3, 4e-4, 8e-4, 2e-4, 5e-4, 5e-4, 0.0, -3e-4])


def test_linear_rest_is_the_solution_of_the_static_equations(physical):
    # K q = k_H Sᵀ r: K holds the contact springs, so the linear rest is one solve
    matrices = assemble(physical)
    q = rest_on_rail(matrices, ContactModel.LINEAR, RAIL)
    k_h = matrices.contact.tangent_stiffness_n_per_m
    expected = np.linalg.solve(matrices.stiffness, k_h * matrices.contact_selection.T @ RAIL)
    np.testing.assert_allclose(q, expected, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(equilibrium_acceleration(matrices, ContactModel.LINEAR, q,
                                                        np.zeros_like(q), RAIL), 0.0, atol=1e-9)


def test_hertz_rest_balances_the_suspension_with_the_contact_forces(physical):
    matrices = assemble(physical)
    q = rest_on_rail(matrices, ContactModel.HERTZ, RAIL)
    force = contact_force_n(matrices, ContactModel.HERTZ, RAIL, matrices.contact_selection @ q)
    load = matrices.contact_selection.T @ (force - matrices.contact.static_load_n)
    np.testing.assert_allclose(matrices.suspension_stiffness @ q, load, rtol=0,
                               atol=1e-6 * matrices.contact.static_load_n)
    # the Hertz law of the compression δ0 + r − z: P0 at δ0
    level = contact_force_n(matrices, ContactModel.HERTZ, np.zeros(8), np.zeros(8))
    np.testing.assert_allclose(level, matrices.contact.static_load_n, rtol=1e-12)


def test_a_motion_is_accelerated_by_its_unbalanced_forces(physical):
    # from rest on a level rail, a velocity alone is damped: q̈ = −M⁻¹ C q̇
    matrices = assemble(physical)
    velocity = np.linspace(-0.1, 0.1, matrices.dof_count)
    accel = equilibrium_acceleration(matrices, ContactModel.HERTZ, np.zeros_like(velocity),
                                     velocity, np.zeros(8))
    np.testing.assert_allclose(accel, -(matrices.damping @ velocity) / np.diag(matrices.mass),
                               rtol=1e-12, atol=1e-12)


def test_newton_that_does_not_converge_says_so(physical):
    with pytest.raises(ConvergenceError, match='did not converge in 1 iterations'):
        rest_on_rail(assemble(physical), ContactModel.HERTZ, RAIL, max_iterations=1)
