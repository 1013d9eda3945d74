"""A system compiled to step: its matrices and the linear output matrix or the Hertz stepper.

For linear contact one product of the output matrix with [X, window] (the state X = [q, q̇, q̈]
and the step's window of rail samples) gives all of a step's outputs; its modal filter bank
gives those of a whole run. Nonlinear (Hertz) contact has its own stepper.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from railvib_ros.model.assembly import assemble, dof_names, DOF_INDEX, HUB_DOFS, SystemMatrices
from railvib_ros.model.filterbank import modal_filter_bank, ModalFilterBank
from railvib_ros.model.integrator import linear_propagator, LinearPropagator, WHEEL_COUNT
from railvib_ros.model.outputs import FLOOR_POINT_NAMES
from railvib_ros.model.parameters import ContactModel, SimulationSettings, VehicleParameters
from railvib_ros.model.reconstruction import ReconstructionKernel

if TYPE_CHECKING:
    from railvib_ros.model.hertz import HertzStepper

__all__ = ['compile_model', 'CompiledModel', 'floor_point_map', 'linear_filter_bank',
           'linear_output_matrix', 'output_layout', 'OutputLayout']


@dataclass(frozen=True)
class OutputLayout:
    """Where things are in the state X = [q, q̇, q̈] (3n) of an n-DOF system and in the rows
    of its linear output matrix: the state, then the rail at the step end, the contact-force
    fluctuations and the floor accelerations."""

    dofs: int
    hub_accel: slice        # the hubs' DOFs are contiguous (assembly.HUB_DOFS)
    state: slice
    end_rail: slice
    force: slice
    floor: slice
    # the rows a run returns per step: hub accelerations, contact forces, floor accelerations
    run_rows: np.ndarray


@functools.lru_cache(maxsize=None)
def output_layout(dofs: int) -> OutputLayout:
    """The layout of an n-DOF system's state and linear output matrix (one per n, cached)."""
    state = 3 * dofs
    hub_accel = slice(2 * dofs + int(HUB_DOFS[0]), 2 * dofs + int(HUB_DOFS[-1]) + 1)
    force = slice(state + WHEEL_COUNT, state + 2 * WHEEL_COUNT)
    return OutputLayout(dofs=dofs, hub_accel=hub_accel, state=slice(0, state),
                        end_rail=slice(state, state + WHEEL_COUNT), force=force,
                        floor=slice(state + 2 * WHEEL_COUNT, None),
                        run_rows=np.r_[np.arange(state)[hub_accel],
                                       np.arange(force.start, force.stop),
                                       force.stop + np.arange(len(FLOOR_POINT_NAMES))])


def floor_point_map(params: VehicleParameters) -> np.ndarray:
    """(3, n) map from DOF accelerations to the car floor's vertical acceleration above the
    front bogie pivot, the car centre and the rear bogie pivot (on the centre line)."""
    rows = np.zeros((len(FLOOR_POINT_NAMES), len(dof_names(params))))
    for row, x in enumerate((params.bogie_half_spacing_m, 0.0, -params.bogie_half_spacing_m)):
        rows[row, DOF_INDEX['car_bounce']] = 1.0
        rows[row, DOF_INDEX['car_pitch']] = x
    return rows


def linear_output_matrix(params: VehicleParameters, matrices: SystemMatrices,
                         linear: LinearPropagator) -> np.ndarray:
    """[T | W] with rows appended for the rail at the step end, the contact-force
    fluctuations k_H·(r_end − z_hub) and the floor accelerations: on [X, window], one product
    gives all of a linear step's outputs."""
    n = matrices.dof_count
    end_rows = np.hstack([np.zeros((WHEEL_COUNT, 3 * n)),
                          np.kron(linear.end_weights, np.eye(WHEEL_COUNT))])
    force_rows = matrices.contact.tangent_stiffness_n_per_m * (
        end_rows - matrices.contact_selection @ linear.step_matrix[:n])
    floor_rows = floor_point_map(params) @ linear.step_matrix[2 * n:3 * n]
    return np.vstack([linear.step_matrix, end_rows, force_rows, floor_rows])


def _dofs_of(output_matrix: np.ndarray) -> int:
    """n of an output matrix: its rows are the state (3n), the end rail, the contact forces
    and the floor accelerations."""
    return (output_matrix.shape[0] - 2 * WHEEL_COUNT - len(FLOOR_POINT_NAMES)) // 3


def linear_filter_bank(output_matrix: np.ndarray,
                       input_samples_per_step: int) -> ModalFilterBank:
    """The modal filter bank of a linear step (:func:`linear_output_matrix`) for the outputs
    of a run: hub accelerations, contact-force fluctuations, floor accelerations."""
    layout = output_layout(_dofs_of(output_matrix))
    return modal_filter_bank(output_matrix[layout.state], output_matrix[layout.run_rows],
                             dynamic_size=2 * layout.dofs, channels=WHEEL_COUNT,
                             samples_per_step=input_samples_per_step)


@dataclass(frozen=True)
class CompiledModel:
    """A system ready to step: matrices and either the linear propagator or the Hertz stepper."""

    params: VehicleParameters
    matrices: SystemMatrices
    # linear contact: [T | W] with rows appended for the rail at the step end, the contact
    # force fluctuations and the floor accelerations: one product gives all the step's outputs
    output_matrix: np.ndarray | None
    hertz: HertzStepper | None


def compile_model(params: VehicleParameters, settings: SimulationSettings,
                  kernel: ReconstructionKernel, input_samples_per_step: int) -> CompiledModel:
    """Assemble and factor the system for ``params``, stepped with ``settings`` on the rail
    that ``kernel`` reconstructs from ``input_samples_per_step`` samples a step."""
    matrices = assemble(params)
    if settings.contact_model is ContactModel.LINEAR:
        linear = linear_propagator(matrices, output_step_s=settings.output_step_s,
                                   substeps=settings.substeps, integrator=settings.integrator,
                                   kernel=kernel, input_samples_per_step=input_samples_per_step)
        return CompiledModel(params=params, matrices=matrices, hertz=None,
                             output_matrix=linear_output_matrix(params, matrices, linear))
    # numba (its compiled step) loads only for Hertz contact: 0.4 s off every other start
    from railvib_ros.model.hertz import HertzStepper

    hertz = HertzStepper(matrices=matrices, kernel=kernel,
                         interval_s=settings.output_step_s / input_samples_per_step,
                         intervals=input_samples_per_step, tolerance_n=settings.hertz_tolerance_n)
    return CompiledModel(params=params, matrices=matrices, output_matrix=None, hertz=hertz)
