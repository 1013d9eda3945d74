"""The steady-state response of the linear model to a smooth rail: the reference for accuracy.

Solved in the frequency domain, with no time stepping and no sampled rail: it is the truth
that every integrator and rail reconstruction is measured against (tests and benchmarks).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railvib_ros.model.assembly import HUB_DOFS, SystemMatrices

__all__ = ['MultiSineRail', 'steady_state_motion', 'steady_state_response']


@dataclass(frozen=True)
class MultiSineRail:
    """A smooth rail seen by the front axle: r(t) = Σ_i Im(A_i·e^{i2πf_i t}) per rail.

    Axle j meets the same rail ``delays_s[j]`` later (its distance behind the front axle over
    the speed), so wheel (j, side) sees r_side(t − delays_s[j]).

    Attributes:
        frequencies_hz: (F,) frequencies f_i at the wheel (Hz).
        left_m, right_m: (F,) complex amplitudes A_i of the left and right rail (m).
        delays_s: (4,) axle delays behind the front axle (s).
    """

    frequencies_hz: np.ndarray
    left_m: np.ndarray
    right_m: np.ndarray
    delays_s: np.ndarray

    def wheel_amplitudes_m(self) -> np.ndarray:
        """(F, 8) complex amplitudes under the 8 wheels (WHEEL_NAMES order)."""
        phase = np.exp(-2j * np.pi * np.outer(self.frequencies_hz, self.delays_s))   # (F, 4)
        amplitudes = np.empty((len(self.frequencies_hz), 8), dtype=complex)
        amplitudes[:, 0::2] = self.left_m[:, None] * phase
        amplitudes[:, 1::2] = self.right_m[:, None] * phase
        return amplitudes

    def front_axle(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Left and right rail heights (m) under the front axle at ``times_s``."""
        carrier = np.exp(2j * np.pi * np.outer(times_s, self.frequencies_hz))
        return (carrier @ self.left_m).imag, (carrier @ self.right_m).imag

    def wheels(self, times_s: np.ndarray) -> np.ndarray:
        """(N, 8) rail heights under the 8 wheels at ``times_s`` (m)."""
        carrier = np.exp(2j * np.pi * np.outer(times_s, self.frequencies_hz))
        return (carrier @ self.wheel_amplitudes_m()).imag


def steady_state_response(matrices: SystemMatrices, rail: MultiSineRail,
                          times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state hub accelerations and contact-force fluctuations on a multi-sine rail.

    For linear contact, M q̈ + C q̇ + K q = k_H Sᵀ r(t). Each frequency ω gives
    (K − ω²M + iωC) Q = k_H Sᵀ A, the hub acceleration −ω² S Q and the contact force
    fluctuation P − P0 = k_H (A − S Q); the responses superpose.

    Returns:
        (N, 8) hub vertical accelerations (m/s²) and (N, 8) contact forces minus P0 (N).
    """
    k_h = matrices.contact.tangent_stiffness_n_per_m
    wheel_amplitudes = rail.wheel_amplitudes_m()
    accel = np.zeros((len(times_s), len(HUB_DOFS)))
    force = np.zeros_like(accel)
    for frequency, amplitudes in zip(rail.frequencies_hz, wheel_amplitudes):
        omega = 2.0 * np.pi * frequency
        hub = _hub_solution(matrices, frequency, amplitudes)[HUB_DOFS]
        carrier = np.exp(1j * omega * np.asarray(times_s))[:, None]
        accel += (-omega ** 2 * hub[None, :] * carrier).imag
        force += (k_h * (amplitudes - hub)[None, :] * carrier).imag
    return accel, force


def _hub_solution(matrices: SystemMatrices, frequency_hz: float,
                  amplitudes_m: np.ndarray) -> np.ndarray:
    """Complex DOF amplitudes Q of (K − ω²M + iωC) Q = k_H Sᵀ A."""
    omega = 2.0 * np.pi * frequency_hz
    dynamic = matrices.stiffness - omega ** 2 * matrices.mass + 1j * omega * matrices.damping
    return np.linalg.solve(dynamic, matrices.contact.tangent_stiffness_n_per_m
                           * matrices.contact_selection.T @ amplitudes_m)


def steady_state_motion(matrices: SystemMatrices, rail: MultiSineRail,
                        time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The 25 DOF displacements and velocities of the steady state at ``time_s``."""
    displacement = np.zeros(matrices.mass.shape[0])
    velocity = np.zeros_like(displacement)
    for frequency, amplitudes in zip(rail.frequencies_hz, rail.wheel_amplitudes_m()):
        phasor = _hub_solution(matrices, frequency, amplitudes) * np.exp(
            2j * np.pi * frequency * time_s)
        displacement += phasor.imag
        velocity += (2j * np.pi * frequency * phasor).imag
    return displacement, velocity
