"""The ramp schedule of a live elastic-layer change: stages, blends and progress."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from railvib_ros.errors import ParameterRangeError
from railvib_ros.model.ramp import (
    blended_elastic_layer, check_elastic_layer_change, ElasticLayerPlan, ramp_stage_parameters,
    RampProgress)


def test_stages_go_geometrically_in_ks3_and_linearly_in_cs3_to_the_target(physical, settings):
    settings = dataclasses.replace(settings, output_step_s=1e-3, elastic_layer_ramp_stage_s=0.01)
    start = physical.with_elastic_layer(stiffness_n_per_m=1e8, damping_n_s_per_m=1e4)
    target = start.with_elastic_layer(stiffness_n_per_m=8e8, damping_n_s_per_m=4e4)
    stage_steps, stages = ramp_stage_parameters(start, target, ramp_s=0.03, settings=settings)
    assert stage_steps == 10 and len(stages) == 3
    assert [p.elastic_layer_stiffness_n_per_m for p in stages] == pytest.approx(
        [2e8, 4e8, 8e8], rel=1e-12)
    assert [p.elastic_layer_damping_n_s_per_m for p in stages] == pytest.approx(
        [2e4, 3e4, 4e4], rel=1e-12)
    assert stages[-1] == target
    # less than half a stage rounds to none: the change at once
    assert ramp_stage_parameters(start, target, ramp_s=0.004, settings=settings) == (0,
                                                                                     (target,))


def test_a_blend_is_geometric_in_ks3_and_linear_in_cs3(physical):
    start = physical.with_elastic_layer(stiffness_n_per_m=1e8, damping_n_s_per_m=1e4)
    end = start.with_elastic_layer(stiffness_n_per_m=4e8, damping_n_s_per_m=3e4)
    half = blended_elastic_layer(start, end, 0.5)
    assert half.elastic_layer_stiffness_n_per_m == pytest.approx(2e8, rel=1e-12)
    assert half.elastic_layer_damping_n_s_per_m == pytest.approx(2e4, rel=1e-12)
    assert blended_elastic_layer(start, end, 1.0).elastic_layer_stiffness_n_per_m == \
        pytest.approx(4e8, rel=1e-15)


@pytest.mark.parametrize('stiffness, damping, ramp, word', [
    (0.0, None, 0.0, 'stiffness'), (float('nan'), None, 0.0, 'stiffness'),
    (None, -1.0, 0.0, 'damping'), (None, float('inf'), 0.0, 'damping'),
    (None, None, -0.1, 'ramp'), (None, None, float('nan'), 'ramp')])
def test_a_change_the_model_cannot_take_is_refused(stiffness, damping, ramp, word):
    with pytest.raises(ParameterRangeError, match=word):
        check_elastic_layer_change(stiffness, damping, ramp)


def test_progress_moves_through_each_stage_and_leaves_it_at_its_end():
    first, second = object(), object()
    progress = RampProgress()
    assert not progress.active
    progress.begin(ElasticLayerPlan(models=(first, second), stage_steps=4))
    seen = []
    while progress.active:
        assert progress.advance() is progress.next_stage
        seen.append((progress.weight, progress.past_half))
        progress.blended_params = 'blended'
        done = progress.finish_stage()
        assert (done is None) == (len(seen) % 4 != 0)
        assert (progress.blended_params is None) == (done is not None)
    assert np.array(seen)[:, 0].tolist() == [0.25, 0.5, 0.75, 1.0] * 2
    assert [half for _, half in seen] == [False, True, True, True] * 2
    progress.begin(ElasticLayerPlan(models=(first,), stage_steps=4))
    progress.blended_params = 'blended'
    progress.clear()
    assert not progress.active and progress.blended_params is None
