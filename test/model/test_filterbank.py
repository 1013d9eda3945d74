"""Whole runs as modal filter banks: equal to stepping the step matrix, and more accurate."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from railvib_ros.model import filterbank
from railvib_ros.model.assembly import assemble, DOF_COUNT
from railvib_ros.model.batch import axle_rail_inputs
from railvib_ros.model.filterbank import run_filter_banks
from railvib_ros.model.integrator import newmark_transition
from railvib_ros.model.parameters import Integrator
from railvib_ros.model.compiled import linear_filter_bank, output_layout
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer

STATE = 3 * DOF_COUNT
RUN_ROWS = output_layout(DOF_COUNT).run_rows


def _track_rail(params, steps: int, per_step: int = 1) -> np.ndarray:
    """The default track (FRA class 5, 22.22 m/s) under the 8 wheels, (steps, per_step, 8)."""
    track = load_track_config().preset()
    return axle_rail_inputs(RailProfileSynthesizer.from_preset(track),
                            trailing_m=trailing_distances_m(params), step_count=steps,
                            substeps=per_step, sample_step_m=track.step_m / per_step)


def _stepped(output_matrix, state, samples, steps, per_step, window, dtype=float):
    """The step matrix applied step by step (the reference): outputs (steps, r), X[N]."""
    matrix = output_matrix.astype(dtype)
    state = state.astype(dtype)
    samples = samples.astype(dtype)
    outputs = np.empty((steps, RUN_ROWS.size), dtype=dtype)
    for step in range(steps):
        operand = np.concatenate([state, samples[step * per_step:step * per_step + window]
                                  .ravel()])
        outputs[step] = matrix[RUN_ROWS] @ operand
        state = matrix[:STATE] @ operand
    return outputs, state


def _model(params, settings, per_step=1):
    simulator = VehicleSimulator(params=params, settings=settings,
                                 input_samples_per_step=per_step)
    return simulator._output_matrix, simulator._window


def test_newmark_annihilates_its_acceleration_kernel(physical) -> None:
    # the basis of the reduction to 50 states: T·(h²/4·a, −h/2·a, a) = 0 for any a
    m = assemble(physical)
    step_s = 1e-4
    transition, _ = newmark_transition(m.mass, m.stiffness, m.damping,
                                       m.contact_selection.T, step_s)
    kernel = np.vstack([step_s ** 2 / 4 * np.eye(DOF_COUNT), -step_s / 2 * np.eye(DOF_COUNT),
                        np.eye(DOF_COUNT)])
    residual = transition @ kernel
    assert np.abs(residual).max() < 1e-12 * np.abs(transition).max()


@pytest.mark.parametrize('integrator', [Integrator.EXACT, Integrator.NEWMARK])
def test_stacked_banks_across_blocks_equal_stepping(physical, settings, integrator,
                                                    monkeypatch) -> None:
    # blocks of 7 steps over 50 (the last one of a single step) and three Ks3 at once
    monkeypatch.setattr(filterbank, '_CHUNK_STEPS', 7)
    settings = dataclasses.replace(settings, integrator=integrator, substeps=4)
    steps, per_step = 50, 2
    rail = _track_rail(physical, 200, per_step)[150:]       # on the irregular rail
    models = [_model(physical.with_elastic_layer(stiffness_n_per_m=ks3), settings, per_step)
              for ks3 in (2e6, 1e8, 4e8)]
    window = models[0][1]
    samples = np.vstack([np.tile(rail[0, 0], (window, 1)), rail.reshape(-1, 8)])
    rng = np.random.default_rng(7)
    states = 1e-4 * rng.normal(size=(3, STATE))   # any state, consistent or not
    banks = [linear_filter_bank(matrix, per_step) for matrix, _ in models]
    outputs, finals = run_filter_banks(banks, states, samples, steps)
    for index, (matrix, _) in enumerate(models):
        expected, final = _stepped(matrix, states[index], samples, steps, per_step, window)
        np.testing.assert_allclose(outputs[index, :, :8], expected[:, :8], rtol=0, atol=1e-9)
        np.testing.assert_allclose(outputs[index, :, 8:16], expected[:, 8:16], rtol=0,
                                   atol=1e-6)
        np.testing.assert_allclose(outputs[index, :, 16:], expected[:, 16:], rtol=0,
                                   atol=1e-9)
        np.testing.assert_allclose(finals[index, :2 * DOF_COUNT], final[:2 * DOF_COUNT],
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(finals[index, 2 * DOF_COUNT:], final[2 * DOF_COUNT:],
                                   rtol=0, atol=1e-9)
        single, _ = run_filter_banks([banks[index]], states[index:index + 1], samples, steps)
        np.testing.assert_allclose(single[0], outputs[index], rtol=1e-12, atol=1e-12)
    one, _ = run_filter_banks(banks[:1], states[:1], samples, 1)
    np.testing.assert_allclose(one[0], outputs[0, :1], rtol=1e-12, atol=1e-12)


@pytest.mark.skipif(np.finfo(np.longdouble).eps > 1e-18,
                    reason='needs an extended-precision long double for the reference')
def test_whole_run_is_closer_to_extended_precision_than_the_step_loop(
        physical, settings) -> None:
    # 5 s of the default track, whose long wavelengths lift the vehicle by centimetres: the
    # hub accelerations are then differences of ~1e5 m/s² terms in the step's product
    steps = 5000
    rail = _track_rail(physical, steps)[:, 0]
    matrix, window = _model(physical, settings)
    samples = np.vstack([np.zeros((window - 1, 8)), rail, np.zeros((window, 8))])
    state = np.zeros(STATE)
    truth, _ = _stepped(matrix, state, samples, steps, 1, window, dtype=np.longdouble)
    stepped, _ = _stepped(matrix, state, samples, steps, 1, window)
    whole, _ = run_filter_banks([linear_filter_bank(matrix, 1)], state[None], samples, steps)
    assert np.abs(rail).max() > 0.02
    loop_error = float(np.abs(stepped[:, :8] - truth[:, :8]).max())
    whole_error = float(np.abs(whole[0, :, :8] - truth[:, :8]).max())
    assert whole_error < 1e-10 and whole_error < 0.25 * loop_error


@pytest.mark.parametrize('integrator', [Integrator.EXACT, Integrator.NEWMARK])
@pytest.mark.parametrize('stiffness_n_per_m, damping_n_s_per_m',
                         [(1e3, 0.0), (1e6, 1e6), (1e10, 0.0), (1e10, 1e6)])
def test_the_modal_form_holds_for_extreme_elastic_layers(physical, settings, integrator,
                                                         stiffness_n_per_m,
                                                         damping_n_s_per_m) -> None:
    # the balanced eigenvector matrix stays well conditioned (≤ ~2e2) from a rubber of 1 kN/m
    # to a rigid wheel, undamped to overdamped. Against an extended-precision run: stepped in
    # double, an undamped rigid wheel is itself 1.3e-9 m/s² off after 2 s (the modal form:
    # <= 2.2e-10 m/s², on the 1 kN/m rubber with Newmark)
    extended = np.finfo(np.longdouble).eps < 1e-18
    settings = dataclasses.replace(settings, integrator=integrator)
    params = physical.with_elastic_layer(stiffness_n_per_m=stiffness_n_per_m,
                                         damping_n_s_per_m=damping_n_s_per_m)
    matrix, window = _model(params, settings)
    steps = 2000
    samples = np.vstack([np.zeros((window - 1, 8)), _track_rail(params, steps)[:, 0],
                         np.zeros((window, 8))])
    state = np.zeros(STATE)
    expected, final = _stepped(matrix, state, samples, steps, 1, window, dtype=np.longdouble)
    outputs, finals = run_filter_banks([linear_filter_bank(matrix, 1)], state[None], samples,
                                       steps)
    np.testing.assert_allclose(outputs[0, :, :8], expected[:, :8].astype(float), rtol=0,
                               atol=3e-10 if extended else 3e-9)
    np.testing.assert_allclose(outputs[0, :, 8:16], expected[:, 8:16].astype(float), rtol=0,
                               atol=1e-6)
    np.testing.assert_allclose(finals[0, :2 * DOF_COUNT], final[:2 * DOF_COUNT].astype(float),
                               rtol=0, atol=1e-12)
