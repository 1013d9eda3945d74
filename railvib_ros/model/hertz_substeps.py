"""One output step of the Hertz stepper, compiled (numba): its intervals, levels and sub-steps.

:class:`railvib_ros.model.hertz.HertzStepper` says what a sub-step is (the exact linear step on
the rail polynomial and the remainder g held linear, the 8 hub displacements by Newton's
method) and how the levels adapt; this module takes them as machine code, 16-64 sub-steps per
input interval through an impact: in Python each sub-step was ~10 numpy calls (~45 µs), here
~1.6 µs. Compiled on first use and cached beside the module (``cache=True``);
:func:`compile_step` does it ahead of a real-time loop.
"""
from __future__ import annotations

import numba
import numpy as np

__all__ = ['compile_step', 'take_step']

_NEWTON_TOLERANCE_M = 1e-11    # hub displacement residual: 15 mN of contact force
_NEWTON_ITERATIONS = 50


@numba.njit(cache=True, nogil=True)
def _solve_in_place(matrix: np.ndarray, vector: np.ndarray) -> None:
    """``vector`` ← matrix⁻¹·vector (Gaussian elimination, partial pivoting; both overwritten).
    """
    size = vector.shape[0]
    for column in range(size):
        pivot = column
        for row in range(column + 1, size):
            if abs(matrix[row, column]) > abs(matrix[pivot, column]):
                pivot = row
        if pivot != column:
            for k in range(size):
                matrix[column, k], matrix[pivot, k] = matrix[pivot, k], matrix[column, k]
            vector[column], vector[pivot] = vector[pivot], vector[column]
        for row in range(column + 1, size):
            factor = matrix[row, column] / matrix[column, column]
            for k in range(column, size):
                matrix[row, k] -= factor * matrix[column, k]
            vector[row] -= factor * vector[column]
    for row in range(size - 1, -1, -1):
        total = vector[row]
        for k in range(row + 1, size):
            total -= matrix[row, k] * vector[k]
        vector[row] = total / matrix[row, row]


@numba.njit(cache=True, nogil=True)
def _remainder(compression: float, contact: np.ndarray) -> float:
    """g(δ) = P(δ) − P0 − k_H(δ − δ0) (N); ``contact`` = [c, δ0, P0, k_H]."""
    clamped = max(compression, 0.0)
    return (contact[0] * clamped * np.sqrt(clamped) - contact[2]
            - contact[3] * (compression - contact[1]))


@numba.njit(cache=True, nogil=True)
def _interval(step_t: np.ndarray, shifts: np.ndarray, end_powers: np.ndarray,
              from_end: np.ndarray, hub_from_end: np.ndarray, polynomial: np.ndarray,
              start: np.ndarray, start_remainder_n: np.ndarray, contact: np.ndarray,
              out: np.ndarray) -> bool:
    """``out`` ← [q, q̇] at the end of one input interval of ``len(shifts)`` sub-steps from
    ``start`` (g there ``start_remainder_n``); False where Newton's method did not converge.
    The arrays are one level's (:func:`take_step`)."""
    columns, outputs = step_t.shape
    terms = shifts.shape[1]
    wheels = hub_from_end.shape[0]
    state_size = outputs - wheels
    flat_size = terms * wheels
    operand = np.empty(columns)
    operand[:state_size] = start
    operand[state_size + flat_size:] = start_remainder_n
    linear = np.empty(outputs)             # [q, q̇] of the linear step, then S times it
    hub = np.empty(wheels)
    remainder = np.empty(wheels)
    residual = np.empty(wheels)
    root = np.empty(wheels)
    offset = np.empty(wheels)
    jacobian = np.empty((wheels, wheels))
    for index in range(shifts.shape[0]):
        for q in range(terms):                # the polynomial in this sub-step's σ
            for wheel in range(wheels):
                total = 0.0
                for p in range(terms):
                    total += shifts[index, q, p] * polynomial[p, wheel]
                operand[state_size + q * wheels + wheel] = total
        linear[:] = 0.0
        for k in range(columns):              # column by column: vectorised over the outputs
            value = operand[k]
            for i in range(outputs):
                linear[i] += value * step_t[k, i]
        for wheel in range(wheels):           # δ0 + r at the sub-step end, the first guess
            total = contact[1]
            for p in range(terms):
                total += end_powers[index, p] * polynomial[p, wheel]
            offset[wheel] = total
            total = linear[state_size + wheel]
            for k in range(wheels):
                total += hub_from_end[wheel, k] * operand[state_size + flat_size + k]
            hub[wheel] = total
        converged = False
        for _ in range(_NEWTON_ITERATIONS):
            worst = 0.0
            for wheel in range(wheels):
                compression = offset[wheel] - hub[wheel]
                root[wheel] = np.sqrt(max(compression, 0.0))
                remainder[wheel] = _remainder(compression, contact)
            for wheel in range(wheels):
                total = hub[wheel] - linear[state_size + wheel]
                for k in range(wheels):
                    total -= hub_from_end[wheel, k] * remainder[k]
                residual[wheel] = total
                if not abs(total) <= worst:   # NaN too: never "converged"
                    worst = abs(total)
            if worst < _NEWTON_TOLERANCE_M:
                converged = True
                break
            for wheel in range(wheels):
                for k in range(wheels):
                    jacobian[wheel, k] = hub_from_end[wheel, k] * (
                        1.5 * contact[0] * root[k] - contact[3])
                jacobian[wheel, wheel] += 1.0
            _solve_in_place(jacobian, residual)
            for wheel in range(wheels):
                hub[wheel] -= residual[wheel]
        if not converged:
            return False
        for k in range(state_size):
            total = linear[k]
            for wheel in range(wheels):
                total += from_end[k, wheel] * remainder[wheel]
            operand[k] = total
        operand[state_size + flat_size:] = remainder
    out[:] = operand[:state_size]
    return True


@numba.njit(cache=True, nogil=True)
def take_step(step_t: np.ndarray, shifts: np.ndarray, first_shift: np.ndarray,
              end_powers: np.ndarray, from_end: np.ndarray, hub_from_end: np.ndarray,
              selection: np.ndarray, polynomials: np.ndarray, start: np.ndarray,
              start_rail_m: np.ndarray, contact: np.ndarray, tolerance_n: float,
              levels: np.ndarray) -> np.ndarray:
    """[q, q̇] at the end of one output step (hertz.py's module docstring), interval by
    interval: each taken at two levels, retaken one finer while the estimate exceeds
    ``tolerance_n``, the two combined by Richardson extrapolation.

    Args:
        step_t: (levels, columns, 2n + 8): per level the transpose of [Φ | Γ_rail | Γ_start]
            on [q, q̇, the rail polynomial in the sub-step's σ, g at its start], and of S times
            it (the hubs' share: 8 more rows).
        shifts: (sub-steps of all levels, degree + 1, degree + 1): T_j, sub-step j's polynomial
            from the interval's; level l's are ``first_shift[l]:first_shift[l + 1]``, as the
            rows of ``end_powers`` (s^p at each sub-step end).
        from_end, hub_from_end: (levels, 2n, 8), (levels, 8, 8): from g at the sub-step end,
            and S times it.
        selection: (8, 2n) S over [q, q̇].
        polynomials: (intervals, degree + 1, 8): the rail polynomial of each input interval.
        start, start_rail_m: [q, q̇] and the rail (8, m) at the step start.
        contact: [c, δ0, P0, k_H] of P = c·δ^1.5.
        levels: [the level to start at, sub-steps taken] (int64), updated: the next
            interval's level and the count.

    Returns:
        [q, q̇] at the step end, NaN where Newton's method did not converge.
    """
    state_size = start.shape[0]
    wheels = selection.shape[0]
    top = step_t.shape[0] - 1
    x = start.copy()
    coarse = np.empty(state_size)
    fine = np.empty(state_size)
    g0 = np.empty(wheels)
    rail = start_rail_m.copy()
    for interval in range(polynomials.shape[0]):
        polynomial = polynomials[interval]
        for wheel in range(wheels):
            total = contact[1] + rail[wheel]
            for k in range(state_size):
                total -= selection[wheel, k] * x[k]
            g0[wheel] = _remainder(total, contact)
        level = levels[0]
        runs = 0
        while True:
            if runs == 0:
                ok = _interval(step_t[level], shifts[first_shift[level]:first_shift[level + 1]],
                               end_powers[first_shift[level]:first_shift[level + 1]],
                               from_end[level], hub_from_end[level], polynomial, x, g0,
                               contact, coarse)
                levels[1] += first_shift[level + 1] - first_shift[level]
            else:
                coarse[:] = fine
            finer = level + 1
            ok = ok and _interval(
                step_t[finer], shifts[first_shift[finer]:first_shift[finer + 1]],
                end_powers[first_shift[finer]:first_shift[finer + 1]], from_end[finer],
                hub_from_end[finer], polynomial, x, g0, contact, fine)
            levels[1] += first_shift[finer + 1] - first_shift[finer]
            runs += 1
            if not ok:
                return np.full(state_size, np.nan)
            estimate = 0.0
            for wheel in range(wheels):
                total = 0.0
                for k in range(state_size):
                    total += selection[wheel, k] * (fine[k] - coarse[k])
                estimate = max(estimate, contact[3] * abs(total))
            if estimate <= tolerance_n or finer == top:
                break
            level = finer
        # the estimate goes with τ²: one level coarser where it leaves room for 4x
        levels[0] = level - 1 if level > 0 and 4.0 * estimate <= tolerance_n else level
        for k in range(state_size):
            x[k] = fine[k] + (fine[k] - coarse[k]) / 3.0
        for wheel in range(wheels):           # r at the interval's end: s = 1
            total = 0.0
            for p in range(polynomial.shape[0]):
                total += polynomial[p, wheel]
            rail[wheel] = total
    return x


def compile_step() -> None:
    """Compile (or load from the cache) :func:`take_step` now, on a tiny problem: the first
    Hertz step of a real-time loop must not wait seconds for the compiler."""
    state, wheels = 2, 1
    take_step(np.zeros((2, state + 2 * wheels, state + wheels)), np.ones((3, 1, 1)),
              np.array([0, 1, 3]), np.ones((3, 1)), np.zeros((2, state, wheels)),
              np.zeros((2, wheels, wheels)), np.zeros((wheels, state)), np.zeros((1, 1, wheels)),
              np.zeros(state), np.zeros(wheels), np.array([1.0, 1e-4, 1.0, 1.0]), 1.0,
              np.zeros(2, dtype=np.int64))
