"""Many elastic-layer stiffnesses over one rail input at once (linear contact only).

Each Ks3 value gets its own linear propagator X⁺ = T·X + W·u on the step's window of rail
samples u (see :func:`railvib_ros.model.integrator.linear_propagator`), in modal form, and the
k runs go through :func:`railvib_ros.model.filterbank.run_filter_banks` together: one matrix
product gives every run's modal forcing, one compiled solve all their recursions, one product
the outputs' dependence on the shared windows. It is the code that
:meth:`railvib_ros.model.simulator.VehicleSimulator.run` runs for linear contact, so the result
equals k separate runs there, and stepped runs to their rounding (~1e-9 m/s²), the last steps
on the same continuation of the rail.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

from railvib_ros.errors import ParameterRangeError
from railvib_ros.model.assembly import assemble, WHEEL_NAMES
from railvib_ros.model.compiled import linear_filter_bank, linear_output_matrix
from railvib_ros.model.filterbank import run_filter_banks
from railvib_ros.model.integrator import linear_propagator, WHEEL_COUNT
from railvib_ros.model.parameters import (
    ContactModel, SimulationSettings, VehicleParameters)
from railvib_ros.model.reconstruction import continuation, kernel, ReconstructionKernel
from railvib_ros.model.outputs import ModelOutputs
from railvib_ros.model.wheel_flats import WheelFlat, wheel_flat_heights
from railvib_ros.threads import one_blas_thread

__all__ = ['axle_rail_inputs', 'BatchResult', 'run_batch', 'UniformProfile']


@dataclass(frozen=True)
class BatchResult(ModelOutputs[np.ndarray]):
    """Outputs of :func:`run_batch` (:class:`ModelOutputs`, with the runs first): run r used
    ``stiffness_n_per_m[r]``; time_s (N,), the wheel arrays (k, N, 8), the floor's (k, N, 3);
    linear contact, so contact_lost is where the force is <= 0.

    Attributes:
        stiffness_n_per_m: (k,) Ks3 of each run (N/m).
        static_load_n: P0 per wheel (N).
    """

    stiffness_n_per_m: np.ndarray
    static_load_n: float


def _run_samples(rail: np.ndarray, reconstruction: ReconstructionKernel) -> np.ndarray:
    """The run's rail samples (samples, 8): the window of step i starts at sample i·n.

    Before the first sample the rail is level at 0 (the run starts at rest there); after the
    last it is continued as :meth:`VehicleSimulator.run` continues it.
    """
    per_step = 1 if rail.ndim == 2 else rail.shape[1]
    samples = rail.reshape(-1, WHEEL_COUNT)
    lookahead_steps = -(-reconstruction.lookahead // per_step)
    recent = np.vstack([np.zeros((4, WHEEL_COUNT)), samples])[-4:]
    return np.vstack([np.zeros((reconstruction.history + 1, WHEEL_COUNT)), samples,
                      continuation(recent, lookahead_steps * per_step)])


@one_blas_thread()
def run_batch(params: VehicleParameters, settings: SimulationSettings,
              stiffnesses_n_per_m: np.ndarray | list[float],
              rail_heights_m: np.ndarray) -> BatchResult:
    """Run the model once per Ks3 value over the same rail input, from static equilibrium.

    Args:
        params: the vehicle; its elastic-layer stiffness is replaced by each value in turn
            (damping Cs3 kept).
        settings: output step, sub-steps and integrator (newmark or exact); the contact
            model must be linear.
        stiffnesses_n_per_m: the k Ks3 values (N/m).
        rail_heights_m: (N, 8) rail samples, one per output step, or (N, n, 8), n samples
            per output step (n dividing the sub-steps) — as :meth:`VehicleSimulator.run`
            takes them.

    Raises:
        ParameterRangeError: Hertz contact, a non-finite or non-positive stiffness, or a rail
            array of the wrong shape or with non-finite values.
    """
    if settings.contact_model is not ContactModel.LINEAR:
        raise ParameterRangeError('run_batch needs linear contact (Hertz is nonlinear: use '
                                  'VehicleSimulator per run)')
    stiffness = np.atleast_1d(np.asarray(stiffnesses_n_per_m, dtype=float))
    valid = np.isfinite(stiffness) & (stiffness > 0)
    if stiffness.ndim != 1 or stiffness.size == 0 or not np.all(valid):
        raise ParameterRangeError('stiffnesses must be a non-empty list of finite values > 0 N/m')
    rail = np.asarray(rail_heights_m, dtype=float)
    substeps = settings.substeps
    if not ((rail.ndim == 2 and rail.shape[1] == WHEEL_COUNT)
            or (rail.ndim == 3 and rail.shape[2] == WHEEL_COUNT and rail.shape[1] >= 1
                and substeps % rail.shape[1] == 0)):
        raise ParameterRangeError(f'rail heights must be (N, 8) or (N, n, 8) with n dividing '
                                  f'the {substeps} sub-steps, got shape {rail.shape}')
    if rail.shape[0] == 0 or not np.all(np.isfinite(rail)):
        raise ParameterRangeError('rail heights must be non-empty and finite (m)')
    reconstruction = kernel(settings.rail_reconstruction)
    per_step = 1 if rail.ndim == 2 else rail.shape[1]
    banks = []
    for value in stiffness:
        run_params = params.with_elastic_layer(stiffness_n_per_m=value)
        matrices = assemble(run_params)
        propagator = linear_propagator(matrices, output_step_s=settings.output_step_s,
                                       substeps=substeps, integrator=settings.integrator,
                                       kernel=reconstruction, input_samples_per_step=per_step)
        banks.append(linear_filter_bank(
            linear_output_matrix(run_params, matrices, propagator), per_step))
    count = rail.shape[0]
    # every run from rest in static equilibrium on the level rail before the first sample
    outputs, _ = run_filter_banks(banks, np.zeros((stiffness.size, 3 * matrices.dof_count)),
                                  _run_samples(rail, reconstruction), count)
    static_load = matrices.contact.static_load_n
    force = static_load + outputs[:, :, WHEEL_COUNT:2 * WHEEL_COUNT]
    return BatchResult(stiffness_n_per_m=stiffness,
                       time_s=np.arange(1, count + 1) * settings.output_step_s,
                       hub_acceleration_m_per_s2=np.ascontiguousarray(
                           outputs[:, :, :WHEEL_COUNT]),
                       contact_force_n=force, contact_lost=force <= 0.0,
                       floor_acceleration_m_per_s2=np.ascontiguousarray(
                           outputs[:, :, 2 * WHEEL_COUNT:]),
                       static_load_n=float(static_load))


class UniformProfile(Protocol):
    """What :func:`axle_rail_inputs` needs of a rail profile synthesizer."""

    def evaluate_uniform_many(self, starts_m: np.ndarray, count: int, step_m: float) -> tuple[
            np.ndarray, np.ndarray]:
        """Positions (k, count) and left/right rail heights (k, count, 2) (m) at
        start + n·step, n < count, from each of the k starts."""


def axle_rail_inputs(profile: UniformProfile, *, trailing_m: np.ndarray, step_count: int,
                     substeps: int, sample_step_m: float, start_m: float = 0.0,
                     wheel_flats: Sequence[WheelFlat] = ()) -> np.ndarray:
    """Rail heights under the 8 wheels, one row per sub-step: (step_count, substeps, 8).

    The front axle is at ``start_m`` at t = 0 and advances ``sample_step_m`` per sub-step, so
    the row of sub-step s (1-based over the run) has it at start + s·step; axle j sees the
    profile at its own position, ``trailing_m[j]`` behind (evaluated directly there, no
    interpolation). Positions before the synthesizer's fade-in start give 0 (level rail).
    ``wheel_flats`` are added at the distance rolled since the first sample (as
    :class:`~railvib_ros.model.follower.TrackFollower` adds them).

    Raises:
        ParameterRangeError: for a non-positive count, sub-step count or step.
    """
    if step_count < 1 or substeps < 1 or not sample_step_m > 0:
        raise ParameterRangeError('step_count and substeps must be >= 1 and the step > 0 m')
    trailing = np.asarray(trailing_m, dtype=float)
    samples = step_count * substeps
    _, heights = profile.evaluate_uniform_many(start_m + sample_step_m - trailing, samples,
                                               sample_step_m)
    # (axle, sample, rail) → (sample, axle·rail): the wheels in WHEEL_NAMES order
    wheels = heights.transpose(1, 0, 2).reshape(samples, 2 * trailing.size)
    if wheel_flats:
        wheels += wheel_flat_heights(wheel_flats, WHEEL_NAMES,
                                     np.arange(samples) * sample_step_m)
    return wheels.reshape(step_count, substeps, 2 * trailing.size)
