"""The design study (railvib_ros.analysis.design): statistics, the minimising-interval test,
the grid runner and its tidy table."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.stats

from railvib_ros.analysis.design import (
    at_speed, load_design, METRICS, read_design_table, run_design, run_design_on_dask,
    run_task, summarise, TABLE_COLUMNS, tasks_of, write_design_table)
from railvib_ros.analysis.grid import rail_input, task_rail_input
from railvib_ros.analysis.statistics import minimising_interval, PointSummary
from railvib_ros.errors import ConfigError
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.track.presets import load_track_config

VEHICLE, TRACK = load_vehicle_config(), load_track_config()


def _rows(values: np.ndarray, ks3: np.ndarray) -> list[dict]:
    """Rows of one (excitation, speed, Cs3) with values (k, seeds) of every metric."""
    return [{'excitation': 'e', 'track_support': 'rigid', 'speed_m_per_s': 10.0,
             'cs3_n_s_per_m': 1.0,
             'ks3_n_per_m': float(k), 'seed': seed + 1,
             **{metric: float(values[i, seed]) for metric in METRICS}}
            for i, k in enumerate(ks3) for seed in range(values.shape[1])]


def _summary(values: np.ndarray) -> PointSummary:
    ks3 = np.geomspace(1e6, 1e10, values.shape[0])
    return summarise(_rows(values, ks3), METRICS[0], excitation='e', track_support='rigid',
                     speed_m_per_s=10.0, cs3_n_s_per_m=1.0, confidence=0.9)


def test_summary_is_the_mean_the_seed_percentiles_and_the_student_interval():
    values = np.random.default_rng(3).normal(5.0, 1.0, size=(4, 8))
    s = _summary(values)
    np.testing.assert_allclose(s.mean, values.mean(axis=1))
    np.testing.assert_allclose(s.seeds_high, np.percentile(values, 95, axis=1))
    for i in range(4):   # scipy's own t interval of the mean
        low, high = scipy.stats.t.interval(0.9, 7, loc=values[i].mean(),
                                           scale=scipy.stats.sem(values[i]))
        assert (s.mean_low[i], s.mean_high[i]) == pytest.approx((low, high))


def test_a_v_shaped_metric_has_an_interior_distinguishable_minimum():
    rng = np.random.default_rng(1)
    curve = np.array([3.0, 2.0, 1.0, 2.0, 3.0])
    found = minimising_interval(_summary(curve[:, None] + rng.normal(0, 0.05, (5, 8))), 0.9)
    assert found.best_ks3_n_per_m == pytest.approx(1e8) and found.interior
    assert found.distinguishable and found.low_ks3_n_per_m == found.high_ks3_n_per_m == 1e8


def test_a_flat_metric_is_within_the_scatter():
    found = minimising_interval(_summary(np.random.default_rng(2).normal(1.0, 0.3, (5, 8))),
                                0.9)
    assert not found.distinguishable and not found.worse.any()
    assert (found.low_ks3_n_per_m, found.high_ks3_n_per_m) == (1e6, 1e10)


def test_the_seeds_are_paired():
    # the seeds differ by far more than Ks3 changes the metric, but every seed sees the same
    # 1 % rise with Ks3: paired, the rise is certain; unpaired it would drown in the scatter
    seed_levels = np.random.default_rng(4).normal(10.0, 3.0, size=8)
    values = seed_levels[None, :] * np.array([1.0, 1.01, 1.02])[:, None]
    summary = _summary(values)
    assert summary.mean_high[0] > summary.mean_low[2]     # the means' intervals overlap
    found = minimising_interval(summary, 0.9)
    assert found.best_ks3_n_per_m == 1e6 and found.worse.tolist() == [False, True, True]


@pytest.mark.parametrize('change, message', [
    ({'ks3_n_per_m': {'log_start': 1e8, 'log_stop': 1e6, 'count': 5}}, 'empty or inverted'),
    ({'ks3_n_per_m': {'log_start': 1e6, 'log_stop': 1e8, 'count': 1}},
     'ks3_n_per_m: count: must be in [2, 200]'),
    ({'ks3_n_per_m': []}, 'ks3_n_per_m: must be a non-empty list'),
    ({'seed_count': 0}, 'seed_count: must be in [1, 1000]'),
    ({'cs3_n_s_per_m': [2e4, 2e4]}, 'repeated values'),
    ({'speeds_m_per_s': [-1.0]}, 'speeds_m_per_s: each value must be > 0'),
    ({'excitations': []}, 'excitations: must be a non-empty list'),
    ({'track_supports': 'rigid'}, 'track_supports: must be a non-empty list of track supports'),
    ({'confidence': 1.0}, 'confidence: must be in (0, 1)'),
])
def test_a_bad_design_is_one_line(change, message):
    with pytest.raises(ConfigError) as caught:
        load_design(**change)
    assert message in str(caught.value) and '\n' not in str(caught.value)


def test_an_unknown_excitation_or_a_speed_the_sampling_cannot_carry_is_refused():
    with pytest.raises(ConfigError, match="unknown preset 'cobbles'"):
        tasks_of(load_design(excitations=['cobbles']), VEHICLE, TRACK)
    with pytest.raises(ConfigError, match="unknown track support 'slab'"):
        tasks_of(load_design(track_supports=['slab']), VEHICLE, TRACK)
    with pytest.raises(ConfigError, match='fra_class_4_metro at 150 m/s'):
        # its shortest wavelength, 1.524 m, sampled at 100 Hz: up to 76 m/s only
        moved = dataclasses.replace(TRACK.preset('fra_class_4_metro'), sample_rate_hz=100.0)
        at_speed(moved, 150.0)


def test_a_preset_with_a_band_in_hz_keeps_its_wavelengths_at_another_speed():
    base = TRACK.preset('paper_condition_2')
    moved = at_speed(base, 11.11)
    assert moved.band().wavelengths_m == pytest.approx(base.band().wavelengths_m)


def test_a_small_grid_is_the_same_on_a_local_dask_cluster():
    # dask.distributed: two single-threaded worker processes started for the test
    pytest.importorskip('dask.distributed', reason='dask.distributed not installed (optional)')
    design = load_design(seed_count=2, excitations=['fra_class_6_joint', 'fra_class_6_metro'],
                         speeds_m_per_s=[22.22], cs3_n_s_per_m=[2e3, 2e4], duration_s=6.0,
                         ks3_n_per_m={'log_start': 1e6, 'log_stop': 1e10, 'count': 3},
                         track_supports=['rigid'])
    tasks = tasks_of(design, VEHICLE, TRACK)
    links = []
    on_dask = run_design_on_dask(tasks, workers=2, on_dashboard=links.append)
    assert on_dask == run_design(tasks) and len(on_dask) == 2 * 2 * 2 * 3
    assert links and links[0].startswith('http://')


def test_a_small_grid_runs_the_same_in_two_processes_and_the_table_reads_back(tmp_path):
    design = load_design(seed_count=2, excitations=['fra_class_6_joint'], duration_s=6.0,
                         speeds_m_per_s=[22.22], cs3_n_s_per_m=[2e4],
                         ks3_n_per_m={'log_start': 1e6, 'log_stop': 1e10, 'count': 3},
                         track_supports=['rigid', 'zhai_2004'])
    tasks = tasks_of(design, VEHICLE, TRACK)
    single, pooled = run_design(tasks), run_design(tasks, jobs=2)
    assert single == pooled and len(single) == 2 * 2 * 3
    path = write_design_table(tmp_path / 'table.csv', single)
    assert read_design_table(path) == single
    pandas = pytest.importorskip('pandas')
    frame = pandas.read_csv(path)
    assert list(frame.columns) == list(TABLE_COLUMNS) and len(frame) == 12
    # on ballast the impact has a track to act on: a lower dynamic load than on a rigid rail
    by_support = frame.groupby('track_support')['dynamic_load_factor'].max()
    assert by_support['zhai_2004'] < by_support['rigid']
    frame = frame[frame['track_support'] == 'rigid']
    # the joint (4 mrad at 90 m, crossed by every axle in the run) lifts the load well above P0
    assert frame['dynamic_load_factor'].min() > 1.3
    # two seeds are two realisations of the roughness (the joint's metrics hardly tell them
    # apart): their rail inputs differ by as much as the roughness itself ...
    first, second = ([task for task in tasks if task.seed == seed
                      and task.track_support == 'rigid'][0] for seed in (1, 2))
    rail_1 = task_rail_input(first).copy()
    assert np.sqrt(np.mean((task_rail_input(second) - rail_1) ** 2)) > 0.5 * np.sqrt(
        np.mean(rail_1 ** 2))
    # ... and each seed's rows are its own input's: seed 2's task run alone, its input
    # synthesised afresh, gives the rows the grid gave it
    rail_input.cache_clear()
    assert run_task(second) == [row for row in single
                                if row['seed'] == 2 and row['track_support'] == 'rigid']
