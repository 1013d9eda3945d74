"""The stepping vehicle model: rail heights in, hub accelerations and contact forces out."""
from __future__ import annotations

import collections
import dataclasses
import functools
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from railvib_ros.errors import ParameterRangeError
from railvib_ros.model.assembly import assemble, dof_names, DOF_INDEX, HUB_DOFS, SystemMatrices
from railvib_ros.model.filterbank import modal_filter_bank, ModalFilterBank, run_filter_banks
from railvib_ros.model.hertz import HertzStepper
from railvib_ros.model.integrator import (
    linear_propagator, LinearPropagator, step_window, WHEEL_COUNT)
from railvib_ros.model.parameters import (
    ContactModel, Integrator, SimulationSettings, VehicleParameters)
from railvib_ros.model.reconstruction import continuation, kernel
from railvib_ros.threads import one_blas_thread

__all__ = ['CompiledModel', 'ElasticLayerPlan', 'floor_point_map', 'FLOOR_POINT_NAMES',
           'linear_filter_bank', 'linear_output_matrix', 'ModelOutputs', 'OUTPUT_FIELDS',
           'RunResult', 'StepResult', 'VehicleSimulator']

FLOOR_POINT_NAMES = ('car_floor_front', 'car_floor_centre', 'car_floor_rear')


@dataclass(frozen=True)
class _Layout:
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
def _layout(dofs: int) -> _Layout:
    state = 3 * dofs
    hub_accel = slice(2 * dofs + int(HUB_DOFS[0]), 2 * dofs + int(HUB_DOFS[-1]) + 1)
    force = slice(state + WHEEL_COUNT, state + 2 * WHEEL_COUNT)
    return _Layout(dofs=dofs, hub_accel=hub_accel, state=slice(0, state),
                   end_rail=slice(state, state + WHEEL_COUNT), force=force,
                   floor=slice(state + 2 * WHEEL_COUNT, None),
                   run_rows=np.r_[np.arange(state)[hub_accel], np.arange(force.start, force.stop),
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
    layout = _layout(_dofs_of(output_matrix))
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


@dataclass(frozen=True)
class ElasticLayerPlan:
    """A compiled change of the elastic layer: one model per stage, ``stage_steps`` apart."""

    models: tuple[CompiledModel, ...]
    stage_steps: int


TimeT = TypeVar('TimeT', float, np.ndarray)


@dataclass(frozen=True)
class ModelOutputs(Generic[TimeT]):
    """The model's outputs, of one step (arrays over the 8 wheels, in WHEEL_NAMES order) or of
    many (one row per step): the one list of them that every result type shares.

    Attributes:
        time_s: model time at the end of the step (s).
        hub_acceleration_m_per_s2: vertical hub accelerations (up positive).
        contact_force_n: total wheel-rail contact forces (static P0 included; ≥ 0 with Hertz
            contact, the linear law's may be < 0 where contact_lost).
        contact_lost: True where the wheel is off the rail at the end of the step.
        floor_acceleration_m_per_s2: car floor vertical accelerations (FLOOR_POINT_NAMES).
    """

    time_s: TimeT
    hub_acceleration_m_per_s2: np.ndarray
    contact_force_n: np.ndarray
    contact_lost: np.ndarray
    floor_acceleration_m_per_s2: np.ndarray


OUTPUT_FIELDS = tuple(field.name for field in dataclasses.fields(ModelOutputs))


@dataclass(frozen=True)
class StepResult(ModelOutputs[float]):
    """Outputs of one output step; ``step_index``: steps taken up to and including it."""

    step_index: int = 0


@dataclass(frozen=True)
class RunResult(ModelOutputs[np.ndarray]):
    """Outputs of :meth:`VehicleSimulator.run`: one row per output step."""

    def steps(self, last_step_index: int) -> list[StepResult]:
        """The rows as step results (views), the last one step ``last_step_index``."""
        first = last_step_index - len(self.time_s) + 1
        return [StepResult(time_s=float(time_s), step_index=first + row,
                           hub_acceleration_m_per_s2=self.hub_acceleration_m_per_s2[row],
                           contact_force_n=self.contact_force_n[row],
                           contact_lost=self.contact_lost[row],
                           floor_acceleration_m_per_s2=self.floor_acceleration_m_per_s2[row])
                for row, time_s in enumerate(self.time_s)]


_OUTPUT_WIDTHS = {'time_s': (), 'hub_acceleration_m_per_s2': (WHEEL_COUNT,),
                  'contact_force_n': (WHEEL_COUNT,), 'contact_lost': (WHEEL_COUNT,),
                  'floor_acceleration_m_per_s2': (len(FLOOR_POINT_NAMES),)}


def _as_run(results: list[StepResult]) -> RunResult:
    return RunResult(**{name: np.array([getattr(r, name) for r in results],
                                       dtype=bool if name == 'contact_lost' else float
                                       ).reshape((-1,) + _OUTPUT_WIDTHS[name])
                        for name in OUTPUT_FIELDS})


def _joined(parts: list[RunResult]) -> RunResult:
    if len(parts) < 2:   # no copy of a whole run's arrays
        return parts[0] if parts else _as_run([])
    return RunResult(**{name: np.concatenate([getattr(part, name) for part in parts])
                        for name in OUTPUT_FIELDS})


class VehicleSimulator:
    """The 25-DOF model (and its track support, if any) stepped at a fixed output step,
    starting in static equilibrium.

    Rail samples go in with :meth:`push` (the 8 rail heights under the wheels, m, up positive,
    in WHEEL_NAMES order; ``input_samples_per_step`` of them per output step). Between its
    samples the rail is continued by the settings' reconstruction, which needs
    :attr:`lookahead_steps` pushes of look-ahead: the step that ends at a sample is taken once
    the samples after it have arrived. Sample k is the rail at the end of step k + 1; before
    the first sample the rail is level at the start height (0, or :meth:`start_on_rail`'s).
    """

    def __init__(self, *, params: VehicleParameters, settings: SimulationSettings,
                 input_samples_per_step: int = 1) -> None:
        if (settings.integrator is Integrator.NEWMARK
                and settings.contact_model is ContactModel.HERTZ):
            raise ParameterRangeError(
                'nonlinear Hertz contact runs on the exact propagator: use integrator exact')
        uses_substeps = settings.integrator is Integrator.NEWMARK
        if input_samples_per_step < 1 or (uses_substeps
                                          and settings.substeps % input_samples_per_step):
            raise ParameterRangeError(
                f'input samples per step must be >= 1 and divide the sub-steps '
                f'({settings.substeps}), got {input_samples_per_step}')
        self._settings = settings
        self._rail = kernel(settings.rail_reconstruction)
        self._per_step = input_samples_per_step
        self._window = step_window(self._rail, input_samples_per_step)
        self._lookahead_steps = -(-self._rail.lookahead // input_samples_per_step)
        self._n = len(dof_names(params))   # fixed for the simulator: the track support is
        self._layout = _layout(self._n)
        self._state = np.zeros(3 * self._n)
        self._last_rail = np.zeros(WHEEL_COUNT)
        # rail samples from the window start of the next step on; the first history + 1 rows
        # are the level rail before the first sample
        self._samples = np.zeros((self._window + 2 * input_samples_per_step, WHEEL_COUNT))
        self._sample_count = self._rail.history + 1
        self._pushed = 0
        # [X, window]: the operand of the linear step, reused every step
        self._step_operand = np.zeros(3 * self._n + WHEEL_COUNT * self._window)
        self._step_index = 0
        self._stages: collections.deque = collections.deque()   # ramp stages still ahead
        self._stage_steps = 0
        self._stage_progress = 0
        self._blended_params: VehicleParameters | None = None
        self._substeps_taken = 0
        self._install(self.compile(params))

    def compile(self, params: VehicleParameters) -> CompiledModel:
        """Assemble and factor the system for ``params`` with this simulator's settings.

        Pure (touches no state), so a caller may run it on another thread and
        :meth:`install` the result between two steps.
        """
        settings = self._settings
        matrices = assemble(params)
        if settings.contact_model is ContactModel.LINEAR:
            linear = linear_propagator(matrices, output_step_s=settings.output_step_s,
                                       substeps=settings.substeps,
                                       integrator=settings.integrator, rail=self._rail,
                                       input_samples_per_step=self._per_step)
            return CompiledModel(params=params, matrices=matrices, hertz=None,
                                 output_matrix=linear_output_matrix(params, matrices, linear))
        hertz = HertzStepper(matrices=matrices, rail=self._rail,
                             interval_s=settings.output_step_s / self._per_step,
                             intervals=self._per_step, tolerance_n=settings.hertz_tolerance_n)
        return CompiledModel(params=params, matrices=matrices, output_matrix=None, hertz=hertz)

    def install(self, model: CompiledModel) -> None:
        """Switch to a compiled model from the next step on, keeping q and q̇ continuous.

        The acceleration is re-derived from the equations of motion of the new system at the
        current state and input, so the Newmark history stays consistent.
        """
        self._install(model)
        # a new array: results already handed out hold views of the old one
        self._state = self._state.copy()
        self._state[2 * self._n:] = self._equilibrium_acceleration()

    def _install(self, model: CompiledModel) -> None:
        if model.matrices.dof_count != self._n:
            raise ValueError(f'a model of {model.matrices.dof_count} DOFs cannot replace one of '
                             f'{self._n} (the track support is fixed for a simulator)')
        self._model = model
        self._params = model.params
        self._matrices = model.matrices
        self._static_load_n = model.matrices.contact.static_load_n
        self._tangent_n_per_m = model.matrices.contact.tangent_stiffness_n_per_m
        self._hertz = model.hertz
        self._output_matrix = model.output_matrix
        self._floor_map = floor_point_map(model.params)
        self._bank: ModalFilterBank | None = None   # built by the first run that needs it

    @property
    def params(self) -> VehicleParameters:
        """The parameters in effect at the last step (blended Ks3/Cs3 during a ramp)."""
        return self._blended_params or self._params

    @property
    def matrices(self) -> SystemMatrices:
        """The assembled system currently in effect."""
        return self._matrices

    @property
    def settings(self) -> SimulationSettings:
        """The integration settings."""
        return self._settings

    @property
    def substeps_taken(self) -> int:
        """Sub-steps the nonlinear contact has taken so far (0 for linear contact)."""
        return self._substeps_taken

    @property
    def lookahead_steps(self) -> int:
        """Pushes by which a step's result trails its end sample (the reconstruction's)."""
        return self._lookahead_steps

    @property
    def time_s(self) -> float:
        """Model time at the end of the last step (s)."""
        return self._step_index * self._settings.output_step_s

    @property
    def step_index(self) -> int:
        """Number of output steps taken."""
        return self._step_index

    @property
    def displacement(self) -> np.ndarray:
        """Copy of the DOF displacements from static equilibrium (m, rad; 25 on a rigid
        track, then the track support's: :attr:`SystemMatrices.dof_names`)."""
        return self._state[:self._n].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Copy of the DOF velocities (m/s, rad/s)."""
        return self._state[self._n:2 * self._n].copy()

    @property
    def acceleration(self) -> np.ndarray:
        """Copy of the DOF accelerations (m/s², rad/s²)."""
        return self._state[2 * self._n:].copy()

    def plan_elastic_layer(self, *, stiffness_n_per_m: float | None = None,
                           damping_n_s_per_m: float | None = None,
                           ramp_s: float = 0.0) -> ElasticLayerPlan:
        """Compile a change of Ks3 and/or Cs3 from the values in effect, to :meth:`apply`.

        A live change is a change of the rubber's stiffness (damping) at the current motion:
        q and q̇ are kept and the deviations stay about the static equilibrium of the system
        in effect, so the elastic-layer force changes at once by ΔKs3 times the layer's
        dynamic deflection, and a step change rings the hub modes (~40 m/s² for 1e8 → 2e8
        N/m on the default track). With ``ramp_s`` > 0 the change is spread over that time in
        stages ``elastic_layer_ramp_stage_s`` apart (Ks3 geometric, Cs3 linear between the
        two values), each a fraction of the step, so the output shows the response to the
        new stiffness rather than to the switch. Pure: compiles without touching the state,
        so a caller may run it on another thread.

        Raises:
            ParameterRangeError: for a non-finite or non-positive stiffness, a non-finite or
                negative damping or ramp.
        """
        if stiffness_n_per_m is not None and not (np.isfinite(stiffness_n_per_m)
                                                  and stiffness_n_per_m > 0):
            raise ParameterRangeError(
                f'elastic-layer stiffness must be finite and > 0 N/m, got {stiffness_n_per_m}')
        if damping_n_s_per_m is not None and not (np.isfinite(damping_n_s_per_m)
                                                  and damping_n_s_per_m >= 0):
            raise ParameterRangeError(
                f'elastic-layer damping must be finite and >= 0 N·s/m, got {damping_n_s_per_m}')
        if not (np.isfinite(ramp_s) and ramp_s >= 0):
            raise ParameterRangeError(f'stiffness ramp must be finite and >= 0 s, got {ramp_s}')
        start = self._params
        target = start.with_elastic_layer(stiffness_n_per_m=stiffness_n_per_m,
                                          damping_n_s_per_m=damping_n_s_per_m)
        stage_steps = max(1, int(round(self._settings.elastic_layer_ramp_stage_s
                                       / self._settings.output_step_s)))
        stages = int(round(ramp_s / (stage_steps * self._settings.output_step_s)))
        if stages == 0:   # at once
            return ElasticLayerPlan(models=(self.compile(target),), stage_steps=0)
        fractions = np.arange(1, stages + 1) / stages
        k0, k1 = start.elastic_layer_stiffness_n_per_m, target.elastic_layer_stiffness_n_per_m
        c0, c1 = start.elastic_layer_damping_n_s_per_m, target.elastic_layer_damping_n_s_per_m
        models = tuple(self.compile(start.with_elastic_layer(
            stiffness_n_per_m=k1 if fraction == 1.0 else k0 * (k1 / k0) ** fraction,
            damping_n_s_per_m=c1 if fraction == 1.0 else c0 + (c1 - c0) * fraction))
            for fraction in fractions)
        return ElasticLayerPlan(models=models, stage_steps=stage_steps)

    def apply(self, plan: ElasticLayerPlan) -> None:
        """Carry out ``plan`` from the next step on; replaces what is left of an earlier one.

        A change at once is installed now. A ramp moves from stage to stage over
        ``stage_steps`` steps each: with linear contact every step blends the outputs of the
        two stages' propagators linearly (an effective Ks3 moving every step, so no stage
        switch kicks the hub modes); with Hertz contact each stage is installed whole.
        """
        if plan.stage_steps == 0:
            self._stages.clear()
            self.install(plan.models[0])
            return
        if self._stages and self._stage_progress * 2 >= self._stage_steps:
            self.install(self._stages[0])   # half-way through a stage: start from its end
        self._stages = collections.deque(plan.models)
        self._stage_steps = plan.stage_steps
        self._stage_progress = 0

    def set_elastic_layer(self, *, stiffness_n_per_m: float | None = None,
                          damping_n_s_per_m: float | None = None, ramp_s: float = 0.0) -> None:
        """:meth:`plan_elastic_layer` and :meth:`apply` in one (see there)."""
        self.apply(self.plan_elastic_layer(stiffness_n_per_m=stiffness_n_per_m,
                                           damping_n_s_per_m=damping_n_s_per_m, ramp_s=ramp_s))

    def _advance_ramp(self) -> float | None:
        """Move a ramp on by one step; the blend weight of the next stage, if blending."""
        self._stage_progress += 1
        following = self._stages[0]
        if self._output_matrix is None or following.output_matrix is None:
            if self._stage_progress == 1:            # Hertz: each stage installed whole
                self.install(following)
            return None
        weight = self._stage_progress / self._stage_steps
        start, end = self._params, following.params
        self._blended_params = start.with_elastic_layer(
            stiffness_n_per_m=start.elastic_layer_stiffness_n_per_m ** (1 - weight)
            * end.elastic_layer_stiffness_n_per_m ** weight,
            damping_n_s_per_m=(1 - weight) * start.elastic_layer_damping_n_s_per_m
            + weight * end.elastic_layer_damping_n_s_per_m)
        return weight

    def _finish_stage(self) -> None:
        if self._stage_progress == self._stage_steps:
            following = self._stages.popleft()
            if self._output_matrix is not None:
                self.install(following)
            self._stage_progress = 0
            self._blended_params = None

    def start_on_rail(self, rail_heights_m: np.ndarray, *, tolerance_m: float = 1e-14,
                      max_iterations: int = 50) -> None:
        """Put the vehicle at rest in static equilibrium on the given 8 rail heights (m).

        Solves K_s q = Sᵀ(P(δ0 + r − S q) − P0) by Newton's method (one iteration for linear
        contact), and takes the rail as level at these heights before the first sample. Only
        valid before the first :meth:`push`.

        Raises:
            RuntimeError: after the first push, or if Newton does not converge.
        """
        if self._pushed:
            raise RuntimeError('start_on_rail is only valid before the first push')
        self._rest_on(rail_heights_m, tolerance_m=tolerance_m, max_iterations=max_iterations)

    def restart_on_rail(self, rail_heights_m: np.ndarray) -> None:
        """Begin a new segment: at rest in static equilibrium on these heights, level behind.

        What is still waiting for look-ahead is dropped (:meth:`flush` takes those steps
        first); the step index and model time go on.
        """
        self._sample_count = self._rail.history + 1
        self._rest_on(rail_heights_m)

    def _rest_on(self, rail_heights_m: np.ndarray, *, tolerance_m: float = 1e-14,
                 max_iterations: int = 50) -> None:
        m = self._matrices
        rail = np.asarray(rail_heights_m, dtype=float)
        q = np.zeros(self._n)
        for _ in range(max_iterations):
            hub = m.contact_selection @ q     # the hub over the rail mass under it
            if self._settings.contact_model is ContactModel.LINEAR:
                force = self._contact_force(rail, hub)
                slope = np.full(len(hub), self._tangent_n_per_m)
            else:
                force, slope = m.contact.force_and_slope(
                    m.contact.static_compression_m + rail - hub)
            residual = (m.suspension_stiffness @ q
                        - m.contact_selection.T @ (force - self._static_load_n))
            jacobian = m.suspension_stiffness + m.contact_selection.T @ (
                slope[:, None] * m.contact_selection)
            correction = np.linalg.solve(jacobian, residual)
            q -= correction
            if np.max(np.abs(correction)) < tolerance_m:
                break
        else:
            raise RuntimeError('start_on_rail: Newton did not converge')
        self._state = np.zeros(3 * self._n)   # a new array: results hold views of the old
        self._state[:self._n] = q
        self._last_rail = rail.copy()
        self._samples[:self._sample_count] = rail

    def resume(self, *, displacement: np.ndarray, velocity: np.ndarray,
               rail_history_m: np.ndarray) -> None:
        """Start from a given motion instead of rest: q, q̇ and the rail before the first push.

        Args:
            displacement, velocity: the n DOF displacements (from static equilibrium) and
                velocities at the start.
            rail_history_m: (:attr:`history_samples`, 8) rail samples up to and including
                the start instant, oldest first.

        Raises:
            RuntimeError: after the first push.
            ValueError: for arrays of the wrong shape.
        """
        if self._pushed:
            raise RuntimeError('resume is only valid before the first push')
        history = np.asarray(rail_history_m, dtype=float)
        if history.shape != (self._rail.history + 1, WHEEL_COUNT):
            raise ValueError(f'rail history must be ({self._rail.history + 1}, 8), '
                             f'got {history.shape}')
        self._state[:self._n] = displacement
        self._state[self._n:2 * self._n] = velocity
        self._samples[:self._sample_count] = history
        self._last_rail = history[-1].copy()
        self._state[2 * self._n:] = self._equilibrium_acceleration()

    @property
    def history_samples(self) -> int:
        """Rail samples up to the start instant that :meth:`resume` takes."""
        return self._rail.history + 1

    def _equilibrium_acceleration(self) -> np.ndarray:
        """q̈ = M⁻¹(Sᵀ(P − P0) − K_s q − C q̇) at the current state and last rail input."""
        m = self._matrices
        q, v = self._state[:self._n], self._state[self._n:2 * self._n]
        force = self._contact_force(self._last_rail, m.contact_selection @ q)
        load = m.contact_selection.T @ (force - self._static_load_n)
        return (load - m.suspension_stiffness @ q - m.damping @ v) / np.diag(m.mass)

    def _contact_force(self, rail_m: np.ndarray, hub_over_rail_m: np.ndarray) -> np.ndarray:
        if self._settings.contact_model is ContactModel.LINEAR:
            return self._static_load_n + self._tangent_n_per_m * (rail_m - hub_over_rail_m)
        contact = self._matrices.contact
        return contact.force_n(contact.static_compression_m + rail_m - hub_over_rail_m)

    def push(self, rail_heights_m: np.ndarray) -> StepResult | None:
        """Add the next rail samples; return the step they complete, if any.

        Args:
            rail_heights_m: the 8 rail heights of the next sample (m), or an
                (input_samples_per_step, 8) array of the next samples. The caller guarantees
                finite values (the ROS nodes drop non-finite messages first).

        Returns:
            The outputs of the step that this push completes the look-ahead of, or ``None``
            during the first :attr:`lookahead_steps` pushes.
        """
        rows = np.asarray(rail_heights_m, dtype=float).reshape(-1, WHEEL_COUNT)
        if rows.shape[0] != self._per_step:
            raise ValueError(f'push takes {self._per_step} sample(s) of 8 heights, '
                             f'got {rows.shape[0]}')
        self._pushed += 1
        count = self._sample_count
        self._samples[count:count + self._per_step] = rows
        self._sample_count = count + self._per_step
        if self._sample_count < self._window:
            return None
        result = self._step(self._samples[:self._window])
        self._samples[:self._sample_count - self._per_step] = self._samples[
            self._per_step:self._sample_count]
        self._sample_count -= self._per_step
        return result

    def _step(self, window: np.ndarray) -> StepResult:
        weight = self._advance_ramp() if self._stages else None
        if self._output_matrix is not None:
            operand = self._step_operand
            operand[:3 * self._n] = self._state
            operand[3 * self._n:] = window.ravel()
            outputs = self._output_matrix @ operand
            if weight is not None:
                outputs += weight * (self._stages[0].output_matrix @ operand - outputs)
            layout = self._layout
            self._state = outputs[layout.state]
            end_rail = outputs[layout.end_rail]
            force = self._static_load_n + outputs[layout.force]
            lost = force <= 0.0
            floor = outputs[layout.floor]
        else:
            assert self._hertz is not None  # installed with every Hertz-contact model
            solution = self._hertz.step(self._state, self._last_rail, window)
            self._state = solution.state
            end_rail = solution.rail_m
            force, lost = solution.force_n, solution.lost
            self._substeps_taken += self._hertz.take_substep_count()
            floor = self._floor_map @ self._state[2 * self._n:]
        self._last_rail = end_rail
        self._step_index += 1
        if self._stages:
            self._finish_stage()
        return StepResult(time_s=self.time_s, step_index=self._step_index,
                          hub_acceleration_m_per_s2=self._state[self._layout.hub_accel],
                          contact_force_n=force, contact_lost=lost,
                          floor_acceleration_m_per_s2=floor)

    def flush(self) -> list[StepResult]:
        """Take the steps still waiting for look-ahead, on the rail continued smoothly past
        the last sample (:func:`continuation`); the run ends there (or restarts on a rail)."""
        return [result for result in map(self.push, self._continued()) if result is not None]

    def _continued(self) -> np.ndarray:
        """The pushes that :meth:`flush` makes: (look-ahead steps, samples per step, 8)."""
        # the buffer holds the samples not yet stepped past, with the level rail before the
        # first (look-ahead + history rows: more than the continuation's four)
        continued = continuation(self._samples[:self._sample_count],
                                 self._lookahead_steps * self._per_step)
        return continued.reshape(-1, self._per_step, WHEEL_COUNT)

    def run(self, rail_heights_m: np.ndarray, *, flush: bool = True) -> RunResult:
        """Push (N, 8) or (N, input_samples_per_step, 8) rail samples; return their steps.

        With ``flush`` the run ends there (:meth:`flush`), so N steps come back. Without it the
        steps whose look-ahead is still missing stay pending for the next :meth:`push` or
        :meth:`run` (as in a stream), and fewer may come back.

        For linear contact the steps after any Ks3 ramp in progress are computed as a whole
        (:mod:`railvib_ros.model.filterbank`): the same outputs as pushing the samples one by
        one, to the step loop's own rounding (< 1e-9 m/s² on the default track), and the same
        state, sample buffer and step index left behind. Hertz contact and a ramp in progress
        (it blends two models per step) are stepped. BLAS runs one thread meanwhile (4.8x
        faster here than its default threads: railvib_ros.threads).
        """
        with one_blas_thread():
            return self._run(rail_heights_m, flush=flush, whole=True)

    def _run(self, rail_heights_m: np.ndarray, *, flush: bool, whole: bool) -> RunResult:
        rail = np.asarray(rail_heights_m, dtype=float)
        rows = rail.reshape(len(rail), -1, WHEEL_COUNT) if len(rail) else rail
        results = []
        pushed = 0
        # pushed one by one: when asked, for Hertz contact (nonlinear) and while a ramp blends
        # two models per step
        while pushed < len(rows) and (not whole or self._output_matrix is None or self._stages):
            result = self.push(rows[pushed])
            pushed += 1
            if result is not None:
                results.append(result)
        parts = [_as_run(results)] if results else []
        if pushed < len(rows):
            parts.append(self._run_linear(rows[pushed:], flush=flush))
        elif flush:
            parts.append(self._run(self._continued(), flush=False, whole=whole))
        return _joined(parts)

    def _run_linear(self, rows: np.ndarray, *, flush: bool) -> RunResult:
        """The steps of pushing ``rows`` (and flushing) one by one, computed as a whole."""
        if rows.shape[1] != self._per_step:
            raise ValueError(f'push takes {self._per_step} sample(s) of 8 heights, '
                             f'got {rows.shape[1]}')
        samples = np.concatenate([self._samples[:self._sample_count],
                                  rows.reshape(-1, WHEEL_COUNT)])
        pushes = len(rows)
        if flush:   # flush's pushes: the continuation of what the buffer would then hold
            continued = continuation(samples[self._steps_in(len(samples)) * self._per_step:],
                                     self._lookahead_steps * self._per_step)
            samples = np.concatenate([samples, continued])
            pushes += self._lookahead_steps
        steps = self._steps_in(len(samples))
        self._pushed += pushes
        first_index = self._step_index
        outputs = np.empty((0, self._layout.run_rows.size))
        if steps:
            assert self._output_matrix is not None  # a linear-contact model is installed
            if self._bank is None:
                self._bank = linear_filter_bank(self._output_matrix, self._per_step)
            run_outputs, states = run_filter_banks([self._bank], self._state[None], samples,
                                                   steps)
            outputs = run_outputs[0]
            self._state = states[0]
            last = samples[(steps - 1) * self._per_step:][:self._window]
            self._last_rail = (self._output_matrix[self._layout.end_rail, 3 * self._n:]
                               @ last.ravel())
            self._step_index += steps
        remaining = samples[steps * self._per_step:]
        self._samples[:len(remaining)] = remaining
        self._sample_count = len(remaining)
        force = self._static_load_n + outputs[:, WHEEL_COUNT:2 * WHEEL_COUNT]
        return RunResult(time_s=np.arange(first_index + 1, self._step_index + 1)
                         * self._settings.output_step_s,
                         hub_acceleration_m_per_s2=np.ascontiguousarray(
                             outputs[:, :WHEEL_COUNT]),
                         contact_force_n=force, contact_lost=force <= 0.0,
                         floor_acceleration_m_per_s2=np.ascontiguousarray(
                             outputs[:, 2 * WHEEL_COUNT:]))

    def _steps_in(self, samples: int) -> int:
        """Steps that pushing ``samples`` buffered samples takes: one per whole window."""
        return max(0, (samples - self._window) // self._per_step + 1)


def _run_step_by_step(simulator: VehicleSimulator, rail_heights_m: np.ndarray, *,
                      flush: bool = True) -> RunResult:
    """:meth:`VehicleSimulator.run` with every step pushed on its own: the reference the
    whole-run path is tested and benchmarked against."""
    return simulator._run(rail_heights_m, flush=flush, whole=False)
