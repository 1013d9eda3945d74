"""The references the model is measured against (tests and benchmarks).

The steady-state response of the linear model to a smooth rail, solved in the frequency
domain with no time stepping and no sampled rail: the truth that every integrator and rail
reconstruction is measured against. The nonlinear model by an independent implicit ODE solver.
And a run pushed step by step: the reference of the whole-run path.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import scipy.integrate

from railvib_ros.model.assembly import HUB_DOFS, SystemMatrices, WHEEL_NAMES
from railvib_ros.model.outputs import RunResult
from railvib_ros.model.parameters import SimulationSettings, VehicleParameters
from railvib_ros.model.reconstruction import kernel, ReconstructionKernel
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_flats import WheelFlat, wheel_flat_heights
from railvib_ros.model.wheel_inputs import trailing_distances_m, wheel_inputs_from_samples

__all__ = ['continuous_wheel_rail', 'CosineDip', 'dip_wheel_samples', 'errors_against',
           'hertz_reference', 'hub_ringing_frequencies_hz', 'MultiSineRail',
           'ringing_frequencies_hz', 'run_step_by_step', 'smooth_rail_errors',
           'steady_state_motion', 'steady_state_response']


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


def steady_state_response(matrices: SystemMatrices, rail: MultiSineRail,
                          times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state hub accelerations and contact-force fluctuations on a multi-sine rail.

    For linear contact, M q̈ + C q̇ + K q = k_H Sᵀ r(t). Each frequency ω gives
    (K − ω²M + iωC) Q = k_H Sᵀ A, the hub accelerations −ω² Q_hub and the contact force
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
        solution = _dof_solution(matrices, frequency, amplitudes)
        hub = solution[HUB_DOFS]
        carrier = np.exp(1j * omega * np.asarray(times_s))[:, None]
        accel += (-omega ** 2 * hub[None, :] * carrier).imag
        force += (k_h * (amplitudes - matrices.contact_selection @ solution)[None, :]
                  * carrier).imag
    return accel, force


def _dof_solution(matrices: SystemMatrices, frequency_hz: float,
                  amplitudes_m: np.ndarray) -> np.ndarray:
    """Complex DOF amplitudes Q of (K − ω²M + iωC) Q = k_H Sᵀ A."""
    omega = 2.0 * np.pi * frequency_hz
    dynamic = matrices.stiffness - omega ** 2 * matrices.mass + 1j * omega * matrices.damping
    return np.linalg.solve(dynamic, matrices.contact.tangent_stiffness_n_per_m
                           * matrices.contact_selection.T @ amplitudes_m)


def steady_state_motion(matrices: SystemMatrices, rail: MultiSineRail,
                        time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The DOF displacements and velocities of the steady state at ``time_s``."""
    displacement = np.zeros(matrices.mass.shape[0])
    velocity = np.zeros_like(displacement)
    for frequency, amplitudes in zip(rail.frequencies_hz, rail.wheel_amplitudes_m()):
        phasor = _dof_solution(matrices, frequency, amplitudes) * np.exp(
            2j * np.pi * frequency * time_s)
        displacement += phasor.imag
        velocity += (2j * np.pi * frequency * phasor).imag
    return displacement, velocity


def smooth_rail_errors(params: VehicleParameters, settings: SimulationSettings, rate_hz: float,
                       frequencies_hz: np.ndarray | list[float], *, duration_s: float = 0.6,
                       speed_m_per_s: float = 22.22,
                       amplitude_m: float = 1e-4) -> tuple[float, float]:
    """Relative RMS errors of the simulator's hub accelerations and contact-force fluctuations.

    A multi-sine rail (amplitudes ``amplitude_m`` × f_0/f, random phases, right rail 0.7 × the
    left with other phases) is sampled at ``rate_hz`` under the front axle, mapped to the
    wheels and stepped from the exact steady state; the outputs are compared with
    :func:`steady_state_response`.
    """
    per_step = int(round(rate_hz * settings.output_step_s))
    frequencies = np.asarray(frequencies_hz, dtype=float)
    rng = np.random.default_rng(1)
    amplitude = amplitude_m * frequencies[0] / frequencies
    rail = MultiSineRail(frequencies, amplitude * np.exp(2j * np.pi * rng.random(len(amplitude))),
                         0.7 * amplitude * np.exp(2j * np.pi * rng.random(len(amplitude))),
                         trailing_distances_m(params) / speed_m_per_s)
    simulator = VehicleSimulator(params=params, settings=settings,
                                 input_samples_per_step=per_step)
    # the stream starts 1 s early, so that the rear axle is on it at t = 0
    warm = int(rate_hz)
    times = (np.arange(-warm, int(duration_s * rate_hz)) + 1) / rate_hz
    left, right = rail.front_axle(times)
    heights = wheel_inputs_from_samples(params, speed_m_per_s * times, left, right,
                                        kernel=kernel(settings.rail_reconstruction))
    # start in the steady state: the slowest mode (car roll, 1.13 Hz, ζ 6.7 %) takes ~15 s
    displacement, velocity = steady_state_motion(simulator.matrices, rail, 0.0)
    history = simulator.history_samples
    simulator.resume(displacement=displacement, velocity=velocity,
                     rail_history_m=heights[warm - history:warm])
    result = simulator.run(heights[warm:].reshape(-1, per_step, 8), flush=False)
    accel, force = steady_state_response(simulator.matrices, rail, result.time_s)
    static = simulator.matrices.contact.static_load_n

    def relative(got, want):
        return np.sqrt(np.mean((got - want) ** 2) / np.mean(want ** 2))

    return (relative(result.hub_acceleration_m_per_s2, accel),
            relative(result.contact_force_n - static, force))


def ringing_frequencies_hz(signal: np.ndarray, step_s: float, order: int) -> np.ndarray:
    """Frequencies of the damped sinusoids in ``signal`` (matrix pencil method).

    Hua & Sarkar, "Matrix pencil method for estimating parameters of exponentially
    damped/undamped sinusoids in noise", IEEE Trans. ASSP 38(5), 1990.
    """
    rows = len(signal) // 2
    hankel = np.array([signal[i:i + rows + 1] for i in range(len(signal) - rows)])
    _, _, vt = np.linalg.svd(hankel, full_matrices=False)
    basis = vt[:order].T
    poles = np.linalg.eigvals(np.linalg.pinv(basis[:-1]) @ basis[1:])
    return np.abs(np.angle(poles)) / (2 * np.pi * step_s)


def hertz_reference(matrices: SystemMatrices, rail: ReconstructionKernel,
                    wheel_samples_m: np.ndarray, step_s: float, *, rtol: float = 1e-9,
                    rail_m: Callable[[float], np.ndarray] | None = None,
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Hub accelerations and contact forces of the nonlinear model by an implicit ODE solver.

    The 25-DOF equations with Hertz contact, M q̈ + C q̇ + K_s q = Sᵀ(P(δ0 + r − S q) − P0),
    integrated by scipy's Radau (implicit Runge-Kutta, order 5, analytic Jacobian) from
    static equilibrium on the rail r(t) that ``rail`` reconstructs from the samples (row k at
    t = k·step; row 0 the start, level before it, held after the last): the same continuous
    input the simulator sees, integrated by an independent method. Given ``rail_m`` (the 8
    wheels' rail at t, m: e.g. :meth:`CosineDip.wheel_heights_m`), r(t) is that instead and the
    samples only say how many steps (the truth of a continuous rail, not of its samples).

    Returns:
        (N, 8) hub accelerations (m/s²) and contact forces (N) at t = step, …, N·step for the
        N rows after the first.
    """
    samples = np.asarray(wheel_samples_m, dtype=float)
    count = samples.shape[0]
    offsets = np.arange(-rail.history, rail.lookahead + 2)

    def sampled_rail_m(t: float) -> np.ndarray:
        start = min(max(int(np.floor(t / step_s)), 0), count - 1)
        fraction = min(max(t / step_s - start, 0.0), 1.0)
        window = samples[np.clip(start + offsets, 0, count - 1)]
        return rail.weights_at(fraction) @ window

    rail_at = sampled_rail_m if rail_m is None else rail_m
    contact = matrices.contact
    selection = matrices.contact_selection
    n = matrices.mass.shape[0]
    inverse_mass = 1.0 / np.diag(matrices.mass)
    stiffness = matrices.suspension_stiffness
    damping = matrices.damping

    def forces(t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return contact.force_and_slope(contact.static_compression_m + rail_at(t)
                                       - selection @ x[:n])

    def derivative(t: float, x: np.ndarray) -> np.ndarray:
        force, _ = forces(t, x)
        accel = inverse_mass * (selection.T @ (force - contact.static_load_n)
                                - stiffness @ x[:n] - damping @ x[n:])
        return np.concatenate([x[n:], accel])

    def jacobian(t: float, x: np.ndarray) -> np.ndarray:
        _, slope = forces(t, x)
        matrix = np.zeros((2 * n, 2 * n))
        matrix[:n, n:] = np.eye(n)
        matrix[n:, :n] = -inverse_mass[:, None] * (stiffness + selection.T @ (
            slope[:, None] * selection))
        matrix[n:, n:] = -inverse_mass[:, None] * damping
        return matrix

    times = step_s * np.arange(1, count)
    solution = scipy.integrate.solve_ivp(
        derivative, (0.0, times[-1]), np.zeros(2 * n), method='Radau', t_eval=times,
        jac=jacobian, rtol=rtol, atol=1e-13, max_step=step_s / 4)
    accel = np.array([derivative(t, x)[n:][HUB_DOFS] for t, x in zip(times, solution.y.T)])
    force = np.array([forces(t, x)[0] for t, x in zip(times, solution.y.T)])
    return accel, force


@dataclass(frozen=True)
class CosineDip:
    """A cosine dip (a dipped joint, a local settlement): ``length_m`` long, starting
    ``start_m`` ahead of the front axle at t = 0, ``depth_m`` deep on the left rail and
    ``right_fraction`` of it on the right, passed at ``speed_m_per_s``."""

    depth_m: float
    speed_m_per_s: float = 22.22
    start_m: float = 0.2
    length_m: float = 0.3
    right_fraction: float = 0.8

    def left_m(self, positions_m: np.ndarray) -> np.ndarray:
        """The left rail's height (m) at track positions (m; the front axle at 0 at t = 0)."""
        along = np.asarray(positions_m, dtype=float) - self.start_m
        inside = (along >= 0.0) & (along <= self.length_m)
        return np.where(inside, -0.5 * self.depth_m * (
            1 - np.cos(2 * np.pi * along / self.length_m)), 0.0)

    def front_axle_rows(self, steps: int, per_step: int = 1) -> np.ndarray:
        """The stream's samples of the dip (steps, per_step, 4): position (m), left and right
        rail (m), bridged flag (0), the first ``per_step``-th of a 1 ms step in."""
        positions = self.speed_m_per_s * 1e-3 / per_step * np.arange(1, steps * per_step + 1)
        left = self.left_m(positions)
        rows = np.column_stack([positions, left, self.right_fraction * left, 0.0 * left])
        return rows.reshape(steps, per_step, 4)

    def wheel_heights_m(self, params: VehicleParameters) -> Callable[[float], np.ndarray]:
        """The 8 wheels' rail at time t (s), continuous (:func:`continuous_wheel_rail`)."""
        return continuous_wheel_rail(
            params, self.speed_m_per_s, left_m=self.left_m,
            right_m=lambda positions_m: self.right_fraction * self.left_m(positions_m))


def continuous_wheel_rail(params: VehicleParameters, speed_m_per_s: float, *,
                          left_m: Callable[[np.ndarray], np.ndarray],
                          right_m: Callable[[np.ndarray], np.ndarray],
                          flats: Sequence[WheelFlat] = ()) -> Callable[[float], np.ndarray]:
    """The 8 wheels' rail at time t (s), continuous (for :func:`hertz_reference`'s
    ``rail_m``): the front axle at speed·t on the rails ``left_m(x)`` and ``right_m(x)``, each
    axle its distance behind it, and each wheel's ``flats`` at the distance rolled, speed·t."""
    positions = -np.repeat(trailing_distances_m(params), 2)
    right = np.tile([False, True], len(positions) // 2)

    def at(t_s: float) -> np.ndarray:
        x = speed_m_per_s * t_s + positions
        heights = np.where(right, right_m(x), left_m(x))
        if flats:
            heights = heights + wheel_flat_heights(flats, WHEEL_NAMES,
                                                   np.array([speed_m_per_s * t_s]))[0]
        return heights

    return at


def errors_against(run: RunResult, accel_m_per_s2: np.ndarray, force_n: np.ndarray, *,
                   compared: slice, static_load_n: float) -> tuple[float, float]:
    """A run's largest contact-force error in P0 and its RMS hub-acceleration error relative
    to the reference's RMS, against a reference's (N, 8) hub accelerations and contact
    forces (:func:`hertz_reference`), over the ``compared`` steps."""
    force_error = np.abs(run.contact_force_n[compared] - force_n[compared]).max()
    accel_error = np.sqrt(np.mean((run.hub_acceleration_m_per_s2[compared]
                                   - accel_m_per_s2[compared]) ** 2)
                          / np.mean(accel_m_per_s2[compared] ** 2))
    return float(force_error / static_load_n), float(accel_error)


def dip_wheel_samples(params: VehicleParameters, rail: ReconstructionKernel, depth_m: float,
                      steps: int, *, speed_m_per_s: float = 22.22,
                      step_s: float = 1e-3) -> np.ndarray:
    """Wheel rail samples (steps + 1, 8) of :class:`CosineDip` ``depth_m`` deep, the front
    axle's samples mapped to the wheels as the simulator node does; row 0 the start."""
    dip = CosineDip(depth_m, speed_m_per_s=speed_m_per_s)
    positions = speed_m_per_s * step_s * np.arange(steps + 1)
    left = dip.left_m(positions)
    return wheel_inputs_from_samples(params, positions, left, dip.right_fraction * left,
                                     kernel=rail)


def hub_ringing_frequencies_hz(params: VehicleParameters,
                               settings: SimulationSettings) -> tuple[float, float]:
    """The hub ringing frequency seen in the output, and the continuous system's (Hz).

    A smooth 20 ms, 5 µm dip under one wheel, then a level rail: the hub rings freely; its
    frequency is estimated from the 1 kHz hub acceleration by the matrix pencil
    (:func:`ringing_frequencies_hz`, the estimate nearest the truth) and compared with the
    highest damped natural frequency of the continuous state matrix (eigenvalues, no time
    stepping: the hub-on-contact modes).
    """
    samples = np.zeros((400, 8))
    samples[100:121, 0] = -5e-6 * (1 - np.cos(2 * np.pi * np.arange(21) / 20))
    simulator = VehicleSimulator(params=params, settings=settings)
    accel = simulator.run(samples).hub_acceleration_m_per_s2[140:240, 0]
    estimated = ringing_frequencies_hz(accel, settings.output_step_s, order=16)
    matrices = simulator.matrices
    n = matrices.mass.shape[0]
    inverse_mass = 1.0 / np.diag(matrices.mass)
    state = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-inverse_mass[:, None] * matrices.stiffness,
                       -inverse_mass[:, None] * matrices.damping]])
    true_hz = float(np.abs(np.linalg.eigvals(state).imag).max() / (2 * np.pi))
    return float(estimated[np.argmin(np.abs(estimated - true_hz))]), true_hz


def run_step_by_step(simulator: VehicleSimulator, rail_heights_m: np.ndarray, *,
                     flush: bool = True) -> RunResult:
    """:meth:`VehicleSimulator.run` with every step pushed on its own (:meth:`push`, then
    :meth:`flush` if ``flush``): the reference the whole-run path is tested and benchmarked
    against."""
    results = [result for result in map(simulator.push, np.asarray(rail_heights_m, dtype=float))
               if result is not None]
    return RunResult.of_steps(results + simulator.flush() if flush else results)
