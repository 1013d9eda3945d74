"""Nonlinear Hertz contact on the exact linear propagator, with adaptive sub-steps.

The contact force is split into its tangent at the static point and a remainder,

    P(δ) − P0 = k_H·(δ − δ0) + g(δ),   δ = δ0 + r − z,

so that M q̈ + C q̇ + K q = k_H Sᵀ r + Sᵀ g with K = K_s + k_H SᵀS the linear-contact system.
The linear part is integrated exactly over each sub-step on the rail polynomial
(:func:`railvib_ros.model.integrator.polynomial_hold_transition`); g, small while the wheel
stays near its static load, is held linear over the sub-step between its values at the two
ends (first-order hold). Its end value depends on the end state, which leaves 8 equations for
the hub displacements z, z = z_lin + F·g(δ0 + r − z), solved by Newton's method (Jacobian
I + F·diag(P′ − k_H)). A wheel with δ ≤ 0 is off the rail and carries 0 N.

That hold is second order in the sub-step τ. Every output step is therefore taken twice, with
2^level and 2^(level+1) sub-steps per input interval, and the two end states are combined by
Richardson extrapolation, x = x_fine + (x_fine − x_coarse)/3, which cancels the τ² term
(Hairer, Nørsett & Wanner, Solving Ordinary Differential Equations I, §II.9). Their difference,
as a contact force k_H·max|z_fine − z_coarse|, estimates the error: while it exceeds
``tolerance_n`` the step is retaken two levels finer (up to 2^6 sub-steps), and the level falls
back one per step when it does not — fine around loss of contact and impact, coarse in normal
running, where g is small and the result is the linear model's to within g.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgesv

from railvib_ros.errors import ConvergenceError
from railvib_ros.model.assembly import SystemMatrices
from railvib_ros.model.integrator import polynomial_hold_transition
from railvib_ros.model.reconstruction import ReconstructionKernel

__all__ = ['HertzStepper', 'HertzStep']

MAX_LEVEL = 6                   # 64 sub-steps per input interval (15.6 µs at 1 kHz input)
_NEWTON_TOLERANCE_M = 1e-11     # hub displacement residual: 15 mN of contact force
_NEWTON_ITERATIONS = 50


@dataclass(frozen=True)
class HertzStep:
    """Outputs at the end of one output step."""

    state: np.ndarray           # [q, q̇, q̈] (3n)
    force_n: np.ndarray         # total contact forces (8, ≥ 0)
    lost: np.ndarray            # True where the wheel is off the rail
    rail_m: np.ndarray          # the rail heights at the step end (8, m)


@dataclass(frozen=True)
class _Level:
    # per sub-step j: [Φ | G_j | Γ_start] (2n × (2n + (degree + 1)·8 + 8)) on
    # [q, q̇, rail polynomial of the interval, g at the sub-step start]
    linear_step: np.ndarray     # (sub-steps, 2n, …)
    from_end: np.ndarray        # (2n×8) from g at the sub-step end
    end_powers: np.ndarray      # (sub-steps, degree + 1): s^p at each sub-step end
    hub_from_end: np.ndarray    # F = S·from_end (8×8)


class HertzStepper:
    """Steps the model (25 DOFs and any track support) with nonlinear Hertz contact (see the
    module docstring).

    Args:
        matrices: the assembled system.
        kernel: the rail reconstruction (its polynomial over each input interval).
        interval_s: one input interval (s).
        intervals: input intervals per output step.
        tolerance_n: the error estimate (N of contact force) above which a step is refined.
    """

    def __init__(self, *, matrices: SystemMatrices, kernel: ReconstructionKernel,
                 interval_s: float, intervals: int, tolerance_n: float) -> None:
        self._matrices = matrices
        self._contact = matrices.contact
        self._kernel = kernel
        self._intervals = intervals
        self._tolerance_n = tolerance_n
        self._k_h = matrices.contact.tangent_stiffness_n_per_m
        self._inverse_mass = 1.0 / np.diag(matrices.mass)
        selection = matrices.contact_selection
        load = np.hstack([self._k_h * selection.T, selection.T])     # rail (8), g (8)
        # S over [q, q̇]: the hubs' displacements over the rail masses under them
        self._selection = np.hstack([selection, np.zeros_like(selection)])
        self._levels = [self._level(load, interval_s, level) for level in range(MAX_LEVEL + 1)]
        self._level_now = 0
        self._substeps = 0
        self._identity = np.eye(selection.shape[0])

    def _level(self, load: np.ndarray, interval_s: float, level: int) -> _Level:
        m = self._matrices
        count = 2 ** level
        degree = self._kernel.degree
        transition, gammas = polynomial_hold_transition(
            m.mass, m.stiffness, m.damping, load, interval_s / count, max(degree, 1))
        wheels = m.contact_selection.shape[0]
        dofs = m.dof_count
        rail_gammas = gammas[:degree + 1, :2 * dofs, :wheels]    # (q, 2n, 8)
        g_start = gammas[0, :2 * dofs, wheels:]
        g_slope = gammas[1, :2 * dofs, wheels:]
        # sub-step j of n covers s = (j + σ)/n: r = Σ_p u_p ((j + σ)/n)^p = Σ_q σ^q (T_j u)_q
        powers = np.arange(degree + 1)
        from_rail = np.empty((count, 2 * dofs, (degree + 1) * wheels))
        for index in range(count):
            shift = np.array([[math.comb(p, q) * index ** (p - q) / count ** p if p >= q else 0.0
                               for p in powers] for q in powers])               # T_j[q, p]
            from_rail[index] = np.einsum('qsm,qp->spm', rail_gammas, shift).reshape(
                2 * dofs, -1)
        from_end = g_slope
        phi = np.broadcast_to(transition[:2 * dofs, :2 * dofs],
                              (count, 2 * dofs, 2 * dofs))
        from_start = np.broadcast_to(g_start - g_slope, (count,) + g_start.shape)
        return _Level(linear_step=np.ascontiguousarray(np.concatenate(
                          [phi, from_rail, from_start], axis=2)),
                      from_end=from_end,
                      end_powers=((np.arange(1, count + 1) / count)[:, None] ** powers),
                      hub_from_end=np.ascontiguousarray(self._selection @ from_end))

    def remainder_n(self, compression_m: np.ndarray) -> np.ndarray:
        """g(δ) = P(δ) − P0 − k_H(δ − δ0) (N)."""
        contact = self._contact
        return (contact.force_n(compression_m) - contact.static_load_n
                - self._k_h * (compression_m - contact.static_compression_m))

    def step(self, state: np.ndarray, start_rail_m: np.ndarray,
             window: np.ndarray) -> HertzStep:
        """Advance ``state`` (3n) over one output step on the step's rail-sample window.

        Args:
            state: [q, q̇, q̈] at the step start.
            start_rail_m: the rail heights at the step start (8, m).
            window: the step's rail samples (window × 8).
        """
        coefficients = self._kernel.coefficients.T                   # (degree + 1, window)
        polynomials = [coefficients @ window[index:index + self._kernel.window]
                       for index in range(self._intervals)]
        dofs = self._matrices.dof_count
        start = state[:2 * dofs]
        level = self._level_now
        while True:
            coarse, coarse_count = self._run(level, start, start_rail_m, polynomials)
            fine, fine_count = self._run(level + 1, start, start_rail_m, polynomials)
            self._substeps += coarse_count + fine_count
            estimate_n = self._k_h * float(np.abs(self._selection @ (fine - coarse)).max())
            if estimate_n <= self._tolerance_n or level + 1 == MAX_LEVEL:
                break
            level = min(level + 2, MAX_LEVEL - 1)
        self._level_now = max(level - 1, 0)
        x = fine + (fine - coarse) / 3.0
        end_rail = polynomials[-1].sum(axis=0)                      # r at s = 1
        compression = self._contact.static_compression_m + end_rail - self._selection @ x
        force = self._contact.force_n(compression)
        m = self._matrices
        accel = self._inverse_mass * (m.contact_selection.T @ (force - self._contact.static_load_n)
                                      - m.suspension_stiffness @ x[:dofs]
                                      - m.damping @ x[dofs:])
        return HertzStep(state=np.concatenate([x, accel]), force_n=force,
                         lost=compression <= 0.0, rail_m=end_rail)

    def take_substep_count(self) -> int:
        """Sub-steps taken since the last call (both runs of every step)."""
        count, self._substeps = self._substeps, 0
        return count

    def _run(self, level_index: int, start: np.ndarray, start_rail_m: np.ndarray,
             polynomials: list[np.ndarray]) -> tuple[np.ndarray, int]:
        """[q, q̇] at the step end with 2^level sub-steps per interval, and their count."""
        level = self._levels[level_index]
        contact = self._contact
        coefficient = contact.coefficient_n_per_m1_5
        offset0 = contact.static_compression_m
        static_load = contact.static_load_n
        k_h = self._k_h
        selection = self._selection
        dofs = self._matrices.dof_count
        identity = self._identity
        flat_size = polynomials[0].size
        operand = np.empty(2 * dofs + flat_size + identity.shape[0])
        x = start
        operand[2 * dofs + flat_size:] = self.remainder_n(offset0 + start_rail_m - selection @ x)
        substeps = level.linear_step.shape[0]
        for polynomial in polynomials:
            operand[2 * dofs:2 * dofs + flat_size] = polynomial.ravel()
            ends = offset0 + level.end_powers @ polynomial               # δ0 + r at the ends
            for index in range(substeps):
                operand[:2 * dofs] = x
                linear = level.linear_step[index] @ operand
                hub_linear = selection @ linear
                remainder = operand[2 * dofs + flat_size:]
                hub = hub_linear + level.hub_from_end @ remainder
                offset = ends[index]
                for _ in range(_NEWTON_ITERATIONS):
                    compression = offset - hub
                    root = np.sqrt(np.maximum(compression, 0.0))
                    remainder = (coefficient * np.maximum(compression, 0.0) * root - static_load
                                 - k_h * (compression - offset0))
                    residual = hub - hub_linear - level.hub_from_end @ remainder
                    if np.abs(residual).max() < _NEWTON_TOLERANCE_M:
                        break
                    jacobian = identity + level.hub_from_end * (1.5 * coefficient * root - k_h)
                    hub = hub - dgesv(jacobian, residual)[2]
                else:
                    raise ConvergenceError('Hertz contact: Newton did not converge')
                x = linear + level.from_end @ remainder
                operand[2 * dofs + flat_size:] = remainder
        return x, len(polynomials) * substeps
