"""Time integration of the 25-DOF model: an exact propagator and Newmark-β.

The state is X = [q, q̇, q̈] (3n values, 75 for the vehicle on a rigid track; deviations from
static equilibrium). Between its samples the rail is a polynomial of a window of samples
(:mod:`railvib_ros.model.reconstruction`), so for linear contact every scheme is one linear
map over one output step,

    X⁺ = T·X + W·[r_a, …, r_b],

on the window of rail samples that the step's reconstruction needs. ``T`` and ``W`` are built
once per system (and again when Ks3 changes), so one output step costs one matrix-vector
product whatever the number of sub-steps or input samples per step. ``exact`` integrates the
rail polynomial with the matrix exponential (no integration error at all: the only error left
is the reconstruction's); ``newmark`` is the paper's average-acceleration scheme.

Nonlinear Hertz contact builds on the exact map (:mod:`railvib_ros.model.hertz`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from railvib_ros.model.assembly import SystemMatrices, WHEEL_NAMES
from railvib_ros.model.parameters import Integrator
from railvib_ros.model.reconstruction import ReconstructionKernel

__all__ = ['compose_intervals', 'linear_propagator', 'LinearPropagator', 'NEWMARK_ALPHA',
           'NEWMARK_DELTA', 'newmark_frequency_ratio', 'newmark_history_matrix',
           'newmark_polynomial_transition', 'newmark_transition', 'NewmarkConstants',
           'polynomial_hold_transition', 'rail_weights', 'step_window', 'WHEEL_COUNT']

NEWMARK_ALPHA = 0.25  # paper eq. 21: α (β in most texts)
NEWMARK_DELTA = 0.5   # paper eq. 21: δ (γ in most texts)
WHEEL_COUNT = len(WHEEL_NAMES)


@dataclass(frozen=True)
class NewmarkConstants:
    """The constants c0…c7 of paper eq. 21 for step ``dt_s``."""

    c0: float
    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float
    c7: float

    @classmethod
    def for_step(cls, dt_s: float) -> NewmarkConstants:
        """Return the constants of paper eq. 21 for time step ``dt_s`` (s)."""
        alpha, delta = NEWMARK_ALPHA, NEWMARK_DELTA
        return cls(c0=1.0 / (alpha * dt_s ** 2), c1=delta / (alpha * dt_s),
                   c2=1.0 / (alpha * dt_s), c3=1.0 / (2.0 * alpha) - 1.0,
                   c4=delta / alpha - 1.0, c5=dt_s / 2.0 * (delta / alpha - 2.0),
                   c6=dt_s * (1.0 - delta), c7=delta * dt_s)


def newmark_history_matrix(mass: np.ndarray, damping: np.ndarray,
                           constants: NewmarkConstants) -> np.ndarray:
    """Return H (n×3n) with H·[q, q̇, q̈] = M(c0 q + c2 q̇ + c3 q̈) + C(c1 q + c4 q̇ + c5 q̈)."""
    k = constants
    return np.hstack([k.c0 * mass + k.c1 * damping, k.c2 * mass + k.c4 * damping,
                      k.c3 * mass + k.c5 * damping])


def newmark_transition(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                       load_map: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """One Newmark step of M q̈ + C q̇ + K q = B·r as X⁺ = T·X + B_r·r⁺ (paper eq. 20).

    The effective stiffness K + c0 M + c1 C is factored once (Cholesky: it is symmetric
    positive definite for positive masses).

    Args:
        mass, stiffness, damping: n×n matrices.
        load_map: B, n×m map from the input r (m values) to the load vector.
        dt_s: time step (s).

    Returns:
        T (3n×3n) and B_r (3n×m).
    """
    n = mass.shape[0]
    k = NewmarkConstants.for_step(dt_s)
    factor = scipy.linalg.cho_factor(stiffness + k.c0 * mass + k.c1 * damping)
    displacement_from_state = scipy.linalg.cho_solve(
        factor, newmark_history_matrix(mass, damping, k))
    displacement_from_input = scipy.linalg.cho_solve(factor, load_map)
    # q̈⁺ = c0 (q⁺ − q) − c2 q̇ − c3 q̈ ;  q̇⁺ = q̇ + c6 q̈ + c7 q̈⁺  (paper eq. 20)
    identity = np.eye(n)
    zero = np.zeros((n, n))
    accel_from_state = k.c0 * displacement_from_state - np.hstack(
        [k.c0 * identity, k.c2 * identity, k.c3 * identity])
    accel_from_input = k.c0 * displacement_from_input
    velocity_from_state = np.hstack([zero, identity, k.c6 * identity]) + k.c7 * accel_from_state
    velocity_from_input = k.c7 * accel_from_input
    transition = np.vstack([displacement_from_state, velocity_from_state, accel_from_state])
    input_map = np.vstack([displacement_from_input, velocity_from_input, accel_from_input])
    return transition, input_map


def polynomial_hold_transition(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                               load_map: np.ndarray, dt_s: float,
                               degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact one-step map of M q̈ + C q̇ + K q = B·r for an input polynomial over the step.

    With x = [q, q̇], ẋ = A x + E r and r(t) = Σ_p u_p (t/h)^p on [0, h], the solution is
    x(h) = e^{Ah} x(0) + Σ_p Γ_p u_p with Γ_p = ∫₀^h e^{A(h−τ)} E (τ/h)^p dτ. All Γ_p come from
    one matrix exponential of the block matrix [[A h, E h, 0, …], [0, 0, I, …], …, [0, …, 0]]
    (a chain of integrators; Van Loan, "Computing integrals involving the matrix exponential",
    IEEE Trans. Automatic Control 23(3), 1978): its block (0, p + 1) is Γ_p / p!. The
    acceleration is appended from the equation of motion, q̈(h) = M⁻¹(B r(h) − K q − C q̇).

    Returns:
        T (3n×3n) on X = [q, q̇, q̈] and Γ (degree + 1, 3n, m).
    """
    n, m = mass.shape[0], load_map.shape[1]
    mass_inverse = np.diag(1.0 / np.diag(mass)) if _is_diagonal(mass) else np.linalg.inv(mass)
    size = 2 * n + (degree + 1) * m
    augmented = np.zeros((size, size))
    augmented[:n, n:2 * n] = np.eye(n) * dt_s
    augmented[n:2 * n, :n] = -mass_inverse @ stiffness * dt_s
    augmented[n:2 * n, n:2 * n] = -mass_inverse @ damping * dt_s
    augmented[n:2 * n, 2 * n:2 * n + m] = mass_inverse @ load_map * dt_s
    for power in range(degree):
        row = 2 * n + power * m
        augmented[row:row + m, row + m:row + 2 * m] = np.eye(m)
    exponential = scipy.linalg.expm(augmented)
    phi = exponential[:2 * n, :2 * n]
    accel_state = np.hstack([-mass_inverse @ stiffness, -mass_inverse @ damping])
    accel_input = mass_inverse @ load_map
    transition = np.zeros((3 * n, 3 * n))
    transition[:2 * n, :2 * n] = phi
    transition[2 * n:, :2 * n] = accel_state @ phi
    gammas = np.zeros((degree + 1, 3 * n, m))
    for power in range(degree + 1):
        column = 2 * n + power * m
        gamma = math.factorial(power) * exponential[:2 * n, column:column + m]
        gammas[power, :2 * n] = gamma
        gammas[power, 2 * n:] = accel_state @ gamma + accel_input   # r(h) = Σ_p u_p
    return transition, gammas


def newmark_polynomial_transition(mass: np.ndarray, stiffness: np.ndarray,
                                  damping: np.ndarray, load_map: np.ndarray, dt_s: float,
                                  substeps: int, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """``substeps`` Newmark steps over [0, h] on r(t) = Σ_p u_p (t/h)^p, as one map.

    The load of sub-step j is B·r(j·h/n) (Newmark uses the load at the end of each step), so
    X_n = T^n X_0 + Σ_p Γ_p u_p with Γ_p = Σ_j T^{n−j} B_r (j/n)^p.

    Returns:
        T^n (3n×3n) and Γ (degree + 1, 3n, m), as :func:`polynomial_hold_transition`.
    """
    transition, input_map = newmark_transition(mass, stiffness, damping, load_map,
                                               dt_s / substeps)
    composed = np.eye(transition.shape[0])
    gammas = np.zeros((degree + 1, transition.shape[0], load_map.shape[1]))
    for index in range(1, substeps + 1):
        composed = transition @ composed
        gammas = transition @ gammas
        gammas += (index / substeps) ** np.arange(degree + 1)[:, None, None] * input_map
    return composed, gammas


def compose_intervals(transition: np.ndarray, gammas: np.ndarray, kernel: ReconstructionKernel,
                      intervals: int) -> tuple[np.ndarray, np.ndarray]:
    """Compose ``intervals`` input intervals, each X⁺ = T·X + Σ_p Γ_p u_p, into one map.

    The rail polynomial of interval i comes from its window of samples through the
    reconstruction kernel, u_p = Σ_o coefficients[o, p]·r_{i+o}; the windows of consecutive
    intervals overlap, and together they span :func:`step_window` samples.

    Returns:
        T_n (3n×3n) and W (3n×(window·m)) with X_n = T_n·X_0 + W·[r_a, r_{a+1}, …], the samples
        of the window in time order, the m wheels of each sample together.
    """
    m = gammas.shape[2]
    per_interval = np.einsum('wp,psm->swm', kernel.coefficients, gammas).reshape(
        gammas.shape[1], kernel.window * m)
    composed = np.eye(transition.shape[0])
    inputs = np.zeros((transition.shape[0], step_window(kernel, intervals) * m))
    for index in range(intervals):
        composed = transition @ composed
        inputs = transition @ inputs
        inputs[:, index * m:(index + kernel.window) * m] += per_interval
    return composed, inputs


def step_window(kernel: ReconstructionKernel, intervals: int) -> int:
    """Samples in the window of one output step of ``intervals`` input intervals."""
    return kernel.window + intervals - 1


def rail_weights(kernel: ReconstructionKernel, intervals: int,
                 times: np.ndarray) -> np.ndarray:
    """Weights (len(times), window) of the step window's samples in the rail at ``times``.

    ``times`` are in input intervals from the start of the output step, in (0, intervals].
    """
    times = np.asarray(times, dtype=float)
    interval = np.clip(np.ceil(times).astype(int) - 1, 0, intervals - 1)
    weights = np.zeros((times.size, step_window(kernel, intervals)))
    for row, (index, time) in enumerate(zip(interval, times)):
        weights[row, index:index + kernel.window] = kernel.weights_at(time - index)
    return weights


def _is_diagonal(matrix: np.ndarray) -> bool:
    return bool(np.all(matrix == np.diag(np.diag(matrix))))


@dataclass(frozen=True)
class LinearPropagator:
    """One output step of the linear-contact model: X⁺ = T·X + W·[r_a, …] on a sample window.

    Attributes:
        transition: T (3n×3n).
        input_map: W (3n×8·window) on the step's window of rail samples (time order, the 8
            wheels of each sample together; see :func:`compose_intervals`).
        step_matrix: [T | W], so that one product with [X, window] is the whole step.
        end_weights: (window,) weights of the window's samples in the rail at the step's end
            (what the contact force of that instant is computed from).
    """

    transition: np.ndarray
    input_map: np.ndarray
    step_matrix: np.ndarray
    end_weights: np.ndarray


def linear_propagator(matrices: SystemMatrices, *, output_step_s: float, substeps: int,
                      integrator: Integrator, kernel: ReconstructionKernel,
                      input_samples_per_step: int = 1) -> LinearPropagator:
    """Build the linear-contact propagator over one output step.

    Args:
        matrices: the assembled system.
        output_step_s: output step h (s).
        substeps: Newmark sub-steps per output step (a multiple of the input samples per
            step); the exact propagator integrates each input interval in one piece.
        integrator: ``exact`` (matrix exponential of the rail polynomial: exact for the
            reconstructed rail) or ``newmark``.
        kernel: how the rail continues between its samples.
        input_samples_per_step: rail samples per output step (1 for a stream at the output
            rate, e.g. 10 for a 10 kHz stream under a 1 kHz output).
    """
    k_h = matrices.contact.tangent_stiffness_n_per_m
    load_map = k_h * matrices.contact_selection.T
    interval_s = output_step_s / input_samples_per_step
    if integrator is Integrator.EXACT:
        transition, gammas = polynomial_hold_transition(
            matrices.mass, matrices.stiffness, matrices.damping, load_map, interval_s,
            kernel.degree)
    else:
        transition, gammas = newmark_polynomial_transition(
            matrices.mass, matrices.stiffness, matrices.damping, load_map, interval_s,
            substeps // input_samples_per_step, kernel.degree)
    composed, inputs = compose_intervals(transition, gammas, kernel, input_samples_per_step)
    end_weights = rail_weights(kernel, input_samples_per_step,
                               np.array([float(input_samples_per_step)]))[0]
    return LinearPropagator(transition=composed, input_map=inputs,
                            step_matrix=np.hstack([composed, inputs]), end_weights=end_weights)


def newmark_frequency_ratio(frequency_hz: float, step_s: float) -> float:
    """Apparent / true frequency of an undamped mode under average-acceleration Newmark.

    The trapezoidal rule maps ωh to 2·atan(ωh/2) per step (no amplitude error, period
    elongation only), so the ratio is 2·atan(ωh/2)/(ωh) — e.g. 0.75 for 357 Hz at 1 ms.
    """
    omega_h = 2.0 * np.pi * frequency_hz * step_s
    return float(2.0 * np.arctan(omega_h / 2.0) / omega_h)
