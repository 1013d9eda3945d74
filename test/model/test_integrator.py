"""The propagators against a textbook case, closed forms and an independent ODE solver."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

from railvib_ros.model.assembly import assemble, DOF_COUNT
from railvib_ros.model.integrator import (
    newmark_polynomial_transition, newmark_transition, polynomial_hold_transition)


def test_textbook_two_dof_case():
    # Bathe, Finite Element Procedures (1996), Example 9.4 (trapezoidal rule, Δt = 0.28):
    # u(step 1) ≈ [0.00673, 0.364], u(step 12) ≈ [1.40, 2.31]
    mass = np.diag([2.0, 1.0])
    stiffness = np.array([[6.0, -2.0], [-2.0, 4.0]])
    load = np.array([0.0, 10.0])
    transition, input_map = newmark_transition(mass, stiffness, np.zeros((2, 2)), np.eye(2),
                                               0.28)
    state = np.concatenate([np.zeros(4), np.linalg.solve(mass, load)])  # ü0 = M⁻¹F
    history = []
    for _ in range(12):
        state = transition @ state + input_map @ load
        history.append(state[:2])
    np.testing.assert_allclose(history[0], [0.00673, 0.364], rtol=5e-3)
    np.testing.assert_allclose(history[11], [1.40, 2.31], rtol=5e-3)


def test_polynomial_hold_of_single_oscillator_ramp():
    # m ẍ + k x = k r with r = t/h over one step, from rest: x(h) = 1 − sin(ωh)/(ωh) and
    # ẋ(h) = (1 − cos ωh)/h — the ramp response of an undamped oscillator (closed form)
    mass, stiffness, h = np.array([[2.0]]), np.array([[50.0]]), 0.1
    transition, gammas = polynomial_hold_transition(mass, stiffness, np.zeros((1, 1)),
                                                    stiffness, h, degree=1)
    omega = 5.0
    assert gammas[1][0, 0] == pytest.approx(1 - np.sin(omega * h) / (omega * h), rel=1e-12)
    assert gammas[1][1, 0] == pytest.approx((1 - np.cos(omega * h)) / h, rel=1e-12)
    assert transition.shape == (3, 3)


def _polynomial_rail(coefficients: np.ndarray, h: float):
    """r(t) = Σ_p c_p (t/h)^p for the 8 wheels (c: (degree + 1, 8))."""
    return lambda t: (coefficients * ((t / h) ** np.arange(len(coefficients)))[:, None]).sum(0)


def test_polynomial_hold_equals_an_independent_ode_solver(physical):
    # the 25-DOF model over one 1 ms step on a quintic rail polynomial, from a random state:
    # against scipy's Radau (implicit, rtol 1e-12) on the same ODE, which knows nothing of
    # matrix exponentials
    matrices = assemble(physical)
    k_h = matrices.contact.tangent_stiffness_n_per_m
    load_map = k_h * matrices.contact_selection.T
    h = 1e-3
    rng = np.random.default_rng(3)
    coefficients = rng.normal(size=(6, 8)) * 1e-5
    rail = _polynomial_rail(coefficients, h)
    transition, gammas = polynomial_hold_transition(matrices.mass, matrices.stiffness,
                                                    matrices.damping, load_map, h, degree=5)
    start = np.concatenate([rng.normal(size=2 * DOF_COUNT) * 1e-6, np.zeros(DOF_COUNT)])
    ours = transition @ start + np.einsum('psm,pm->s', gammas, coefficients)
    inverse_mass = 1.0 / np.diag(matrices.mass)

    def derivative(t, x):
        q, v = x[:DOF_COUNT], x[DOF_COUNT:]
        return np.concatenate([v, inverse_mass * (load_map @ rail(t) - matrices.stiffness @ q
                                                  - matrices.damping @ v)])

    solution = scipy.integrate.solve_ivp(derivative, (0.0, h), start[:2 * DOF_COUNT],
                                         method='Radau', rtol=1e-12, atol=1e-20)
    end = solution.y[:, -1]
    scale = np.abs(end).max()
    np.testing.assert_allclose(ours[:2 * DOF_COUNT], end, rtol=0, atol=1e-7 * scale)
    accel = derivative(h, end)[DOF_COUNT:]
    np.testing.assert_allclose(ours[2 * DOF_COUNT:], accel, rtol=0,
                               atol=1e-7 * np.abs(accel).max())


def test_newmark_converges_at_second_order_on_a_smooth_rail(physical):
    # on the same polynomial rail, Newmark sub-steps approach the exact map ~4× per halving
    # (second order, Hughes, The Finite Element Method (1987), §9.1)
    matrices = assemble(physical)
    load_map = matrices.contact.tangent_stiffness_n_per_m * matrices.contact_selection.T
    coefficients = np.random.default_rng(5).normal(size=(6, 8)) * 1e-5
    coefficients[0] = 0.0   # r(0) = 0: the rest state's zero acceleration is consistent
    exact_t, exact_g = polynomial_hold_transition(matrices.mass, matrices.stiffness,
                                                  matrices.damping, load_map, 1e-3, 5)
    exact = np.einsum('psm,pm->s', exact_g, coefficients)[:2 * DOF_COUNT]
    errors = []
    for substeps in (8, 16, 32):
        _, gammas = newmark_polynomial_transition(matrices.mass, matrices.stiffness,
                                                  matrices.damping, load_map, 1e-3,
                                                  substeps, 5)
        newmark = np.einsum('psm,pm->s', gammas, coefficients)[:2 * DOF_COUNT]
        errors.append(np.abs(newmark - exact).max())
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.6) & (ratios < 4.4)), (errors, ratios)


def test_undamped_free_vibration_conserves_energy(physical):
    # the average-acceleration rule conserves ½q̇ᵀMq̇ + ½qᵀKq exactly for linear undamped
    # systems (Hughes, The Finite Element Method, §9.3); only round-off remains
    matrices = assemble(physical)
    mass, stiffness = matrices.mass, matrices.stiffness
    transition, _ = newmark_transition(mass, stiffness, np.zeros_like(mass),
                                       np.zeros((DOF_COUNT, 1)), 1e-3)
    q0 = np.random.default_rng(7).normal(size=DOF_COUNT) * 1e-4
    state = np.concatenate([q0, np.zeros(DOF_COUNT), -np.linalg.solve(mass, stiffness @ q0)])

    def energy(x):
        q, v = x[:DOF_COUNT], x[DOF_COUNT:2 * DOF_COUNT]
        return 0.5 * v @ mass @ v + 0.5 * q @ stiffness @ q

    initial = energy(state)
    worst = 0.0
    for _ in range(10000):
        state = transition @ state
        worst = max(worst, abs(energy(state) - initial) / initial)
    assert worst < 1e-9
