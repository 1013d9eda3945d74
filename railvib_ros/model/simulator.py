"""The stepping vehicle model: rail heights in, hub accelerations and contact forces out."""
from __future__ import annotations

import numpy as np

from railvib_ros.errors import ParameterRangeError, SimulatorStateError
from railvib_ros.model.assembly import dof_names, SystemMatrices
from railvib_ros.model.compiled import (
    compile_model, CompiledModel, floor_point_map, linear_filter_bank, output_layout)
from railvib_ros.model.equilibrium import equilibrium_acceleration, rest_on_rail
from railvib_ros.model.filterbank import ModalFilterBank, run_filter_banks
from railvib_ros.model.integrator import step_window, WHEEL_COUNT
from railvib_ros.model.outputs import RunResult, StepResult
from railvib_ros.model.parameters import (
    ContactModel, Integrator, SimulationSettings, VehicleParameters)
from railvib_ros.model.ramp import (
    blended_elastic_layer, check_elastic_layer_change, ElasticLayerPlan, ramp_stage_parameters,
    RampProgress)
from railvib_ros.model.reconstruction import continuation, kernel
from railvib_ros.threads import one_blas_thread

__all__ = ['VehicleSimulator']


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
        self._kernel = kernel(settings.rail_reconstruction)
        self._per_step = input_samples_per_step
        self._window = step_window(self._kernel, input_samples_per_step)
        self._lookahead_steps = -(-self._kernel.lookahead // input_samples_per_step)
        # fixed for the simulator: a track support (its DOFs) cannot come or go live
        self._n = len(dof_names(params))
        self._layout = output_layout(self._n)
        self._state = np.zeros(3 * self._n)
        self._last_rail = np.zeros(WHEEL_COUNT)
        # rail samples from the window start of the next step on; the first history + 1 rows
        # are the level rail before the first sample
        self._samples = np.zeros((self._window + 2 * input_samples_per_step, WHEEL_COUNT))
        self._sample_count = self._kernel.history + 1
        self._pushed = 0
        # [X, window]: the operand of the linear step, reused every step
        self._step_operand = np.zeros(3 * self._n + WHEEL_COUNT * self._window)
        self._step_index = 0
        self._ramp = RampProgress()
        self._substeps_taken = 0
        self._install(self.compile(params))

    def compile(self, params: VehicleParameters) -> CompiledModel:
        """Assemble and factor the system for ``params`` with this simulator's settings.

        Pure (touches no state), so a caller may run it on another thread and
        :meth:`install` the result between two steps.
        """
        return compile_model(params, self._settings, self._kernel, self._per_step)

    def install(self, model: CompiledModel) -> None:
        """Switch to a compiled model from the next step on, keeping q and q̇ continuous.

        The acceleration is re-derived from the equations of motion of the new system at the
        current state and input, so the Newmark history stays consistent.

        Raises:
            ParameterRangeError: for a model of another number of DOFs (another track support).
        """
        self._install(model)
        # a new array: results already handed out hold views of the old one
        self._state = self._state.copy()
        self._state[2 * self._n:] = self._equilibrium_acceleration()

    def _install(self, model: CompiledModel) -> None:
        if model.matrices.dof_count != self._n:
            raise ParameterRangeError(
                f'a model of {model.matrices.dof_count} DOFs cannot replace one of {self._n} (the '
                f'track support is fixed for a simulator)')
        self._model = model
        self._params = model.params
        self._matrices = model.matrices
        self._static_load_n = model.matrices.contact.static_load_n
        self._hertz = model.hertz
        self._output_matrix = model.output_matrix
        self._floor_map = floor_point_map(model.params)
        self._bank: ModalFilterBank | None = None   # built by the first run that needs it

    @property
    def ramping(self) -> bool:
        """A live change is being ramped in: every step blends two models (its parameters are
        those of that step only)."""
        return self._ramp.active

    @property
    def params(self) -> VehicleParameters:
        """The parameters in effect at the last step (blended Ks3/Cs3 during a ramp)."""
        return self._ramp.blended_params or self._params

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
    def input_samples_per_step(self) -> int:
        """Rail samples per output step."""
        return self._per_step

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
        dynamic deflection, and a step change rings the hub modes (1e8 → 2e8 N/m on the
        default track: a peak hub acceleration of 20 m/s², 6.5 m/s² in runs at either
        stiffness; docs/model.md). With ``ramp_s`` > 0 the change is spread over that time in
        stages ``elastic_layer_ramp_stage_s`` apart (Ks3 geometric, Cs3 linear between the
        two values), each a fraction of the step, so the output shows the response to the
        new stiffness rather than to the switch. Pure: compiles without touching the state,
        so a caller may run it on another thread.

        Raises:
            ParameterRangeError: for a non-finite or non-positive stiffness, a non-finite or
                negative damping or ramp.
        """
        check_elastic_layer_change(stiffness_n_per_m, damping_n_s_per_m, ramp_s)
        target = self._params.with_elastic_layer(stiffness_n_per_m=stiffness_n_per_m,
                                                 damping_n_s_per_m=damping_n_s_per_m)
        stage_steps, stages = ramp_stage_parameters(self._params, target, ramp_s=ramp_s,
                                                    settings=self._settings)
        return ElasticLayerPlan(models=tuple(map(self.compile, stages)), stage_steps=stage_steps)

    def apply(self, plan: ElasticLayerPlan) -> None:
        """Carry out ``plan`` from the next step on; replaces what is left of an earlier one.

        A change at once is installed now. A ramp moves from stage to stage over
        ``stage_steps`` steps each: with linear contact every step blends the outputs of the
        two stages' propagators linearly (an effective Ks3 moving every step, so no stage
        switch kicks the hub modes); with Hertz contact each stage is installed whole.
        """
        if plan.stage_steps == 0:
            self._ramp.clear()
            self.install(plan.models[0])
            return
        if self._ramp.active and self._ramp.past_half:
            self.install(self._ramp.next_stage)   # half-way through a stage: start from its end
        self._ramp.begin(plan)

    def set_elastic_layer(self, *, stiffness_n_per_m: float | None = None,
                          damping_n_s_per_m: float | None = None, ramp_s: float = 0.0) -> None:
        """:meth:`plan_elastic_layer` and :meth:`apply` in one (see there)."""
        self.apply(self.plan_elastic_layer(stiffness_n_per_m=stiffness_n_per_m,
                                           damping_n_s_per_m=damping_n_s_per_m, ramp_s=ramp_s))

    def _advance_ramp(self) -> float | None:
        """Move a ramp on by one step; the blend weight of the next stage, if blending."""
        following = self._ramp.advance()
        if self._output_matrix is None or following.output_matrix is None:
            if self._ramp.progress == 1:            # Hertz: each stage installed whole
                self.install(following)
            return None
        weight = self._ramp.weight
        self._ramp.blended_params = blended_elastic_layer(self._params, following.params, weight)
        return weight

    def _finish_stage(self) -> None:
        following = self._ramp.finish_stage()
        if following is not None and self._output_matrix is not None:
            self.install(following)

    def start_on_rail(self, rail_heights_m: np.ndarray, *, tolerance_m: float = 1e-14,
                      max_iterations: int = 50) -> None:
        """Put the vehicle at rest in static equilibrium on the given 8 rail heights (m).

        Solves K_s q = Sᵀ(P(δ0 + r − S q) − P0) by Newton's method (one iteration for linear
        contact), and takes the rail as level at these heights before the first sample. Only
        valid before the first :meth:`push`.

        Raises:
            SimulatorStateError: after the first push.
            ConvergenceError: if Newton does not converge.
        """
        if self._pushed:
            raise SimulatorStateError('start_on_rail is only valid before the first push')
        self._rest_on(rail_heights_m, tolerance_m=tolerance_m, max_iterations=max_iterations)

    def restart_on_rail(self, rail_heights_m: np.ndarray) -> None:
        """Begin a new segment: at rest in static equilibrium on these heights, level behind.

        What is still waiting for look-ahead is dropped (:meth:`flush` takes those steps
        first); the step index and model time go on.
        """
        self._sample_count = self.history_samples
        self._rest_on(rail_heights_m)

    def _rest_on(self, rail_heights_m: np.ndarray, *, tolerance_m: float = 1e-14,
                 max_iterations: int = 50) -> None:
        rail = np.asarray(rail_heights_m, dtype=float)
        q = rest_on_rail(self._matrices, self._settings.contact_model, rail,
                         tolerance_m=tolerance_m, max_iterations=max_iterations)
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
            SimulatorStateError: after the first push.
            ParameterRangeError: for a rail history of the wrong shape.
        """
        if self._pushed:
            raise SimulatorStateError('resume is only valid before the first push')
        history = np.asarray(rail_history_m, dtype=float)
        if history.shape != (self.history_samples, WHEEL_COUNT):
            raise ParameterRangeError(f'rail history must be ({self.history_samples}, 8), '
                                      f'got {history.shape}')
        self._state[:self._n] = displacement
        self._state[self._n:2 * self._n] = velocity
        self._samples[:self._sample_count] = history
        self._last_rail = history[-1].copy()
        self._state[2 * self._n:] = self._equilibrium_acceleration()

    @property
    def history_samples(self) -> int:
        """Rail samples up to the start instant that :meth:`resume` takes."""
        return self._kernel.history + 1

    def _equilibrium_acceleration(self) -> np.ndarray:
        """q̈ at the current state and last rail input."""
        return equilibrium_acceleration(self._matrices, self._settings.contact_model,
                                        self._state[:self._n], self._state[self._n:2 * self._n],
                                        self._last_rail)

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
            raise ParameterRangeError(f'push takes {self._per_step} sample(s) of 8 heights, '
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
        weight = self._advance_ramp() if self._ramp.active else None
        if self._output_matrix is not None:
            operand = self._step_operand
            operand[:3 * self._n] = self._state
            operand[3 * self._n:] = window.ravel()
            outputs = self._output_matrix @ operand
            if weight is not None:
                following = self._ramp.next_stage.output_matrix
                assert following is not None   # blending: both stages have linear contact
                outputs += weight * (following @ operand - outputs)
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
        if self._ramp.active:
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
            return self._run(rail_heights_m, flush=flush)

    def _run(self, rail_heights_m: np.ndarray, *, flush: bool) -> RunResult:
        rail = np.asarray(rail_heights_m, dtype=float)
        rows = rail.reshape(len(rail), -1, WHEEL_COUNT) if len(rail) else rail
        results = []
        pushed = 0
        # pushed one by one: for Hertz contact (nonlinear) and while a ramp blends two models
        # per step
        while pushed < len(rows) and (self._output_matrix is None or self._ramp.active):
            result = self.push(rows[pushed])
            pushed += 1
            if result is not None:
                results.append(result)
        parts = [RunResult.of_steps(results)] if results else []
        if pushed < len(rows):
            parts.append(self._run_linear(rows[pushed:], flush=flush))
        elif flush:
            parts.append(self._run(self._continued(), flush=False))
        return RunResult.joined(parts)

    def _run_linear(self, rows: np.ndarray, *, flush: bool) -> RunResult:
        """The steps of pushing ``rows`` (and flushing) one by one, computed as a whole."""
        if rows.shape[1] != self._per_step:
            raise ParameterRangeError(f'push takes {self._per_step} sample(s) of 8 heights, '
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
