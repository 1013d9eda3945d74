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

That hold is second order in the sub-step τ. Every input interval is therefore taken twice,
with 2^level and 2^(level+1) sub-steps, and the two end states are combined by Richardson
extrapolation, x = x_fine + (x_fine − x_coarse)/3, which cancels the τ² term (Hairer, Nørsett
& Wanner, Solving Ordinary Differential Equations I, §II.9). Their difference, as a contact
force k_H·max|z_fine − z_coarse|, estimates the error: while it exceeds the interval's share
of ``tolerance_n`` (per output step) the interval is retaken one level finer (the fine run the
new coarse one; up to 2^6 sub-steps), and the next interval starts one level coarser where the
estimate leaves room for the 4x that costs (it goes with τ²) — fine around loss of contact and
impact, coarse in normal running, where g is small and the result is the linear model's to
within g. Fed the stream at the sub-step rate (10 intervals a step) only the intervals of an
impact's contact events are refined. The step runs compiled
(:mod:`railvib_ros.model.hertz_substeps`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railvib_ros.errors import ConvergenceError
from railvib_ros.model.assembly import SystemMatrices
from railvib_ros.model.hertz_substeps import compile_step, take_step
from railvib_ros.model.integrator import polynomial_hold_transition
from railvib_ros.model.reconstruction import ReconstructionKernel

__all__ = ['HertzStepper', 'HertzStep']

MAX_LEVEL = 6                   # 64 sub-steps per input interval (15.6 µs at 1 kHz input)


@dataclass(frozen=True)
class HertzStep:
    """Outputs at the end of one output step."""

    state: np.ndarray           # [q, q̇, q̈] (3n)
    force_n: np.ndarray         # total contact forces (8, ≥ 0)
    lost: np.ndarray            # True where the wheel is off the rail
    rail_m: np.ndarray          # the rail heights at the step end (8, m)


@dataclass(frozen=True)
class _Levels:
    """The sub-step operators of every level, stacked as :func:`take_step` takes them."""

    step_t: np.ndarray          # (levels, 2n + (degree + 1)·8 + 8, 2n + 8)
    shifts: np.ndarray          # (sub-steps of all levels, degree + 1, degree + 1)
    first_shift: np.ndarray     # level l's rows of shifts, end_powers: [l] to [l + 1]
    end_powers: np.ndarray      # (sub-steps of all levels, degree + 1)
    from_end: np.ndarray        # (levels, 2n, 8)
    hub_from_end: np.ndarray    # (levels, 8, 8)


class HertzStepper:
    """Steps the model (25 DOFs and any track support) with nonlinear Hertz contact (see the
    module docstring).

    Args:
        matrices: the assembled system.
        kernel: the rail reconstruction (its polynomial over each input interval).
        interval_s: one input interval (s).
        intervals: input intervals per output step.
        tolerance_n: the error estimate (N of contact force) of an output step above which
            its intervals are refined (each interval's share: tolerance_n / intervals).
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
        # S over [q, q̇]: the hubs' displacements over the rail masses under them
        self._selection = np.ascontiguousarray(np.hstack([selection, np.zeros_like(selection)]))
        self._levels = self._stacked_levels(interval_s)
        contact = matrices.contact
        self._contact_constants = np.array([
            contact.coefficient_n_per_m1_5, contact.static_compression_m,
            contact.static_load_n, self._k_h])
        self._level_and_count = np.zeros(2, dtype=np.int64)   # the next level, sub-steps
        compile_step()  # before the first step, not in it

    def _stacked_levels(self, interval_s: float) -> _Levels:
        m = self._matrices
        degree = self._kernel.degree
        wheels = m.contact_selection.shape[0]
        dofs = m.dof_count
        load = np.hstack([self._k_h * m.contact_selection.T, m.contact_selection.T])  # r, g
        powers = np.arange(degree + 1)
        step_t, shifts, end_powers, from_end = [], [], [], []
        for level in range(MAX_LEVEL + 1):
            count = 2 ** level
            transition, gammas = polynomial_hold_transition(
                m.mass, m.stiffness, m.damping, load, interval_s / count, max(degree, 1))
            rail_gammas = gammas[:degree + 1, :2 * dofs, :wheels]    # (q, 2n, 8)
            g_start = gammas[0, :2 * dofs, wheels:]
            g_slope = gammas[1, :2 * dofs, wheels:]
            # sub-step j of n covers s = (j + σ)/n: r = Σ_p u_p ((j + σ)/n)^p = Σ_q σ^q (T_j u)_q
            shifts += [[[math.comb(p, q) * index ** (p - q) / count ** p if p >= q else 0.0
                         for p in powers] for q in powers] for index in range(count)]
            end_powers.append((np.arange(1, count + 1) / count)[:, None] ** powers)
            linear_step = np.hstack([transition[:2 * dofs, :2 * dofs],
                                     rail_gammas.transpose(1, 0, 2).reshape(2 * dofs, -1),
                                     g_start - g_slope])
            step_t.append(np.vstack([linear_step, self._selection @ linear_step]).T)
            from_end.append(g_slope)
        return _Levels(step_t=np.ascontiguousarray(step_t), shifts=np.array(shifts),
                       first_shift=2 ** np.arange(MAX_LEVEL + 2) - 1,
                       end_powers=np.ascontiguousarray(np.vstack(end_powers)),
                       from_end=np.ascontiguousarray(from_end),
                       hub_from_end=np.ascontiguousarray(self._selection @ np.array(from_end)))

    def step(self, state: np.ndarray, start_rail_m: np.ndarray,
             window: np.ndarray) -> HertzStep:
        """Advance ``state`` (3n) over one output step on the step's rail-sample window.

        Args:
            state: [q, q̇, q̈] at the step start.
            start_rail_m: the rail heights at the step start (8, m).
            window: the step's rail samples (window × 8).

        Raises:
            ConvergenceError: Newton's method did not converge in a sub-step.
        """
        coefficients = self._kernel.coefficients.T                   # (degree + 1, window)
        polynomials = np.array([coefficients @ window[index:index + self._kernel.window]
                                for index in range(self._intervals)])
        dofs = self._matrices.dof_count
        levels = self._levels
        x = take_step(levels.step_t, levels.shifts, levels.first_shift, levels.end_powers,
                      levels.from_end, levels.hub_from_end, self._selection, polynomials,
                      np.ascontiguousarray(state[:2 * dofs]),
                      np.ascontiguousarray(start_rail_m, dtype=float),
                      self._contact_constants, self._tolerance_n / self._intervals,
                      self._level_and_count)
        if np.isnan(x[0]):
            raise ConvergenceError('Hertz contact: Newton did not converge')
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
        """Sub-steps taken since the last call (both runs of every interval)."""
        count = int(self._level_and_count[1])
        self._level_and_count[1] = 0
        return count
