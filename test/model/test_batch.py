"""The batched runner equals single VehicleSimulator runs stepped one by one; per-axle inputs
sit at each axle."""
from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from railvib_ros.errors import ParameterRangeError
from railvib_ros.model.batch import axle_rail_inputs, run_batch
from railvib_ros.model.parameters import ContactModel, Integrator
from railvib_ros.model.reference import run_step_by_step
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer

KS3 = (1.42e6, 2.42e6, 1.0e8)


def _rail(steps: int, substeps: int) -> np.ndarray:
    rng = np.random.default_rng(3)
    return 1e-5 * np.cumsum(rng.normal(size=(steps, substeps, 8)), axis=0) / np.sqrt(steps)


def _single(physical, settings, ks3, rail):
    return run_step_by_step(VehicleSimulator(
        params=physical.with_elastic_layer(stiffness_n_per_m=ks3), settings=settings,
        input_samples_per_step=1 if rail.ndim == 2 else rail.shape[1]), rail)


@pytest.mark.parametrize('integrator', [Integrator.NEWMARK, Integrator.EXACT])
@pytest.mark.parametrize('substeps, per_substep', [(1, False), (4, True), (4, False)])
def test_batch_equals_single_runs(physical, settings, integrator, substeps,
                                  per_substep) -> None:
    settings = dataclasses.replace(settings, substeps=substeps, integrator=integrator)
    rail = _rail(300, substeps)
    if not per_substep:
        rail = rail[:, -1, :]
    batch = run_batch(physical, settings, KS3, rail)
    for run, ks3 in enumerate(KS3):
        single = _single(physical, settings, ks3, rail)
        np.testing.assert_allclose(batch.hub_acceleration_m_per_s2[run],
                                   single.hub_acceleration_m_per_s2, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.contact_force_n[run], single.contact_force_n,
                                   rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(batch.floor_acceleration_m_per_s2[run],
                                   single.floor_acceleration_m_per_s2, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(batch.contact_lost[run], single.contact_lost)
        np.testing.assert_allclose(batch.time_s, single.time_s, rtol=1e-12)
    assert np.abs(batch.hub_acceleration_m_per_s2).max() > 1e-3   # the input did excite it
    # Ks3 matters: the runs differ.
    assert not np.allclose(batch.hub_acceleration_m_per_s2[0], batch.hub_acceleration_m_per_s2[2])


def test_batch_rejects_hertz_and_bad_shapes(physical, settings) -> None:
    hertz = dataclasses.replace(settings, contact_model=ContactModel.HERTZ)
    with pytest.raises(ParameterRangeError, match='linear'):
        run_batch(physical, hertz, KS3, _rail(10, 1)[:, 0])
    with pytest.raises(ParameterRangeError, match='shape'):
        run_batch(physical, settings, KS3, np.zeros((10, 3, 8)))
    with pytest.raises(ParameterRangeError, match='> 0'):
        run_batch(physical, settings, [1e6, -1.0], np.zeros((10, 8)))


def test_axle_rail_inputs_are_the_profile_at_each_axle(physical) -> None:
    preset = load_track_config().preset('paper_condition_3')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        synth = RailProfileSynthesizer.from_preset(preset)
    substeps, steps = 10, 500
    rail = axle_rail_inputs(synth, trailing_m=trailing_distances_m(physical), step_count=steps,
                            substeps=substeps, sample_step_m=preset.step_m)
    assert rail.shape == (steps, substeps, 8)
    front = (np.arange(steps * substeps) + 1) * preset.step_m     # end of every sub-step
    for axle, behind in enumerate(trailing_distances_m(physical)):
        left, right = synth.evaluate(front - behind)
        np.testing.assert_allclose(rail[:, :, 2 * axle].ravel(), left, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(rail[:, :, 2 * axle + 1].ravel(), right, rtol=1e-9,
                                   atol=1e-15)
    # Trailing axles are still on the level rail before the fade-in start (x <= 0).
    assert np.all(rail[:, :, 4:] == 0.0)      # 0.5 s = 11.1 m < 18 m behind: axles 3-4
    assert np.abs(rail[:, :, 0]).max() > 1e-5
