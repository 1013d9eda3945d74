"""The offline model commands: model_info and simulate."""
from __future__ import annotations

import numpy as np

from railvib_ros.analysis.study import load_study
from railvib_ros.cli import model_info, simulate
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.reference import MultiSineRail, steady_state_response
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m, wheel_inputs_from_samples


def test_model_info_prints_load_sag_and_modes(capsys):
    assert model_info.main(['--preset', 'physical']) == 0
    out = capsys.readouterr().out
    assert '77420.0 N' in out            # P0, paper eq. 16
    assert 'car_bounce' in out and 'hub_axle1_left_bounce' in out
    assert out.count(' Hz ') == 25      # one line per mode


def test_model_info_on_a_track_support_prints_its_layers_and_modes(capsys):
    assert model_info.main(['--preset', 'physical', '--track-support', 'zhai_2004']) == 0
    out = capsys.readouterr().out
    assert 'zhai_2004, static stiffness under a wheel 81.3 MN/m' in out
    assert 'rail_axle1_left_bounce' in out and 'ballast_axle1_left_bounce' in out
    assert out.count(' Hz ') == 25 + 3 * 8   # the vehicle's modes and the track's


def test_model_info_warns_for_as_printed_preset(capsys):
    assert model_info.main(['--preset', 'paper_as_printed']) == 0
    assert 'WARNING: absurd static deflection' in capsys.readouterr().out


def test_model_info_unknown_preset_is_one_line(capsys):
    assert model_info.main(['--preset', 'maglev']) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('railvib model-info: error:') and '\n' not in err


def _profile(path, rows):
    np.savetxt(path, rows, delimiter=',', header='position_m,left_m,right_m', comments='')


def test_simulate_starts_with_every_axle_on_the_profile_and_equals_the_core(tmp_path, capsys):
    positions = 0.0222 * np.arange(2000)
    left = 1e-4 * np.sin(positions) * np.minimum(positions / 5.0, 1.0)
    _profile(tmp_path / 'in.csv', np.column_stack([positions, left, 0.5 * left]))
    assert simulate.main([str(tmp_path / 'in.csv'), str(tmp_path / 'out.csv'),
                          '--ks3', '2e8']) == 0
    config = load_vehicle_config()
    params = config.preset().with_elastic_layer(stiffness_n_per_m=2e8)
    # the first row with the rear axle, the axle span behind the front one, on the profile
    first = int(np.searchsorted(positions, trailing_distances_m(params).max()))
    table = np.loadtxt(tmp_path / 'out.csv', delimiter=',', skiprows=1)
    assert table.shape == (2000 - first, 26)
    np.testing.assert_allclose(table[:, 0], 1e-3 * np.arange(1, 2001 - first), atol=1e-9)
    np.testing.assert_allclose(table[:, 1], positions[first:], atol=1e-6)
    rail = wheel_inputs_from_samples(params, positions, left, 0.5 * left,
                                     kernel=kernel(config.simulation.rail_reconstruction))
    simulator = VehicleSimulator(params=params, settings=config.simulation)
    simulator.start_on_rail(rail[first])
    expected = simulator.run(rail[first:])
    np.testing.assert_allclose(table[:, 2:10], expected.hub_acceleration_m_per_s2,
                               rtol=1e-8, atol=1e-9)
    out = capsys.readouterr().out
    assert 'Ks3 = 2e+08 N/m' in out and 'every axle on the profile' in out
    assert 'statistics from 1 s (settling from rest' in out


def test_simulate_after_its_settling_is_the_steady_state_of_the_continuous_rail(tmp_path):
    # the truth: the linear model's steady state on a multi-sine rail solved in the frequency
    # domain (railvib_ros.model.reference: no time stepping, no sampled rail). From rest, every
    # axle on the rail, the hubs settle within the statistics' settling time (0.15 % RMS here);
    # before, axles entering the profile one by one made 0.43 % from 1 s, 32 % over the run
    config = load_vehicle_config()
    params = config.preset()
    speed_m_per_s, frequencies = 22.22, np.array([1.7, 8.3, 31.0, 97.0])
    amplitudes = 1e-3 * frequencies[0] / frequencies
    phases = np.exp(2j * np.pi * np.random.default_rng(3).random((2, 4)))
    rail = MultiSineRail(frequencies, amplitudes * phases[0], 0.7 * amplitudes * phases[1],
                         trailing_distances_m(params) / speed_m_per_s)
    times = 1e-3 * np.arange(5000)
    left, right = rail.front_axle(times)
    _profile(tmp_path / 'in.csv', np.column_stack([speed_m_per_s * times, left, right]))
    assert simulate.main([str(tmp_path / 'in.csv'), str(tmp_path / 'out.csv')]) == 0
    table = np.loadtxt(tmp_path / 'out.csv', delimiter=',', skiprows=1)
    matrices = VehicleSimulator(params=params, settings=config.simulation).matrices
    truth, _ = steady_state_response(matrices, rail, table[:, 1] / speed_m_per_s)
    settled = table[:, 0] >= load_study().analysis_start_s
    error = table[settled, 2:10] - truth[settled]
    # 0.3 %: twice what it is, below the 0.43 % of axles entering one by one
    assert np.sqrt(np.mean(error ** 2) / np.mean(truth[settled] ** 2)) < 0.003


def test_simulate_rejects_bad_input_with_one_line(tmp_path, capsys):
    bad = tmp_path / 'bad.csv'
    _profile(bad, np.array([[0.0, 0.0, 0.0], [0.02, np.nan, 0.0]]))
    assert simulate.main([str(bad), str(tmp_path / 'o.csv')]) == 2
    assert 'non-finite value at line 3' in capsys.readouterr().err
    bad.write_text('x,y\n1,2\n')
    assert simulate.main([str(bad), str(tmp_path / 'o.csv')]) == 2
    assert 'header must be position_m,left_m,right_m' in capsys.readouterr().err
    _profile(bad, np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    assert simulate.main([str(bad), str(tmp_path / 'o.csv')]) == 2
    assert 'must increase' in capsys.readouterr().err
    _profile(bad, np.array([[0.0, 0.0, 0.0], [0.02, 1.0, 1.0]]))   # a 1 m rail (rail_bounds)
    assert simulate.main([str(bad), str(tmp_path / 'o.csv')]) == 2
    assert 'no plausible rail: rail height 1 m beyond 0.5 m' in capsys.readouterr().err
    _profile(bad, np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]))
    assert simulate.main([str(bad), str(tmp_path / 'o.csv'), '--ks3', '-5']) == 2
    assert '--ks3 must be a finite number > 0' in capsys.readouterr().err
    _profile(bad, np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]))
    assert simulate.main([str(bad), str(tmp_path / 'o.csv')]) == 2
    assert 'must be longer than the axle span (20.5 m)' in capsys.readouterr().err
