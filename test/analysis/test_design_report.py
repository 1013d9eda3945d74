"""railvib_ros.analysis.design_report: the recommendation within the buildable Ks3."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from railvib_ros.analysis.design import load_design, METRICS
from railvib_ros.analysis.design_report import feasible_ks3, recommendation
from railvib_ros.model.presets import load_vehicle_config

KS3 = (1e6, 1e7, 1e8, 1e9, 1e10)
CS3 = (2e3, 2e4, 2e5)


def _rows(levels: dict[str, np.ndarray], cs3_factor: dict[float, float]) -> list[dict]:
    """Rows of one excitation and speed: each metric ``levels[metric][k]`` × a seed factor
    (the same at every Ks3: paired) × a Cs3 factor."""
    seeds = np.random.default_rng(8).normal(1.0, 0.1, 8)
    return [{'excitation': 'e', 'track_support': 'rigid', 'speed_m_per_s': 20.0,
             'cs3_n_s_per_m': c, 'ks3_n_per_m': k, 'seed': s + 1,
             **{m: float(levels.get(m, np.ones(len(KS3)))[i] * seeds[s] * cs3_factor[c])
                for m in METRICS}}
            for c in CS3 for i, k in enumerate(KS3) for s in range(len(seeds))]


def test_the_recommendation_keeps_to_the_buildable_ks3_and_compares_with_the_rigid_wheel():
    design = dataclasses.replace(load_design(), ks3_n_per_m=KS3, cs3_n_s_per_m=CS3,
                                 speeds_m_per_s=(20.0,))
    params = load_vehicle_config().preset(design.vehicle_preset)
    feasible = feasible_ks3(params, design)
    # static compression 74.5, 7.45, 0.745, ... mm: the 1.5 mm limit keeps 1e8 and stiffer
    assert feasible.tolist() == [False, False, True, True, True]
    rows = _rows({'hub_accel_rms_m_per_s2': np.array([1.0, 1.5, 2.0, 2.05, 3.0]),
                  'dynamic_load_factor': np.array([1.0, 1.05, 1.1, 1.12, 1.2]),
                  'floor_awk_m_per_s2': np.array([0.5, 0.45, 0.42, 0.41, 0.4])},
                 {2e3: 1.0, 2e4: 1.02, 2e5: 0.97})
    found = recommendation(rows, design, feasible, excitation='e', track_support='rigid',
                           speed_m_per_s=20.0)
    # the softest layers are better still but cannot be built; 1e9 is 2.5 % worse than 1e8,
    # below the 5 % of design_study.yaml: equal
    assert design.equal_within_fraction == 0.05
    assert (found.low_ks3_n_per_m, found.best_ks3_n_per_m, found.high_ks3_n_per_m) == (
        1e8, 1e8, 1e9)
    assert found.best_cs3_n_s_per_m == 2e5
    assert found.hub_rms_change == pytest.approx(2.0 / 3.0 - 1)
    assert found.load_factor_change == pytest.approx(1.1 / 1.2 - 1)
    assert found.comfort_change == pytest.approx(0.42 / 0.4 - 1)
    # at the reference Cs3 (the grid's middle, 2e4: factor 1.02)
    assert found.comfort_m_per_s2 == pytest.approx(0.42 * 1.02 * np.mean(
        np.random.default_rng(8).normal(1.0, 0.1, 8)))
