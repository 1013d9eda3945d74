"""The track support under each wheel: statics, the config, and the model's contact on it."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from railvib_ros.config import config_path
from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.model.assembly import assemble, dof_names, DOF_COUNT, static_equilibrium
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.reference import (
    dip_wheel_samples, errors_against, hertz_reference, run_step_by_step)
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.track_support import rail_seats_per_wheel, static_stiffness_n_per_m

SUPPORTS = ('jenkins_1974', 'zhai_2004')


def test_zhai_track_is_the_rail_seat_spread_over_the_beam_length(vehicle_config):
    # Zhai, Wang & Lin (2004), J. Sound Vib. 270: per rail seat pad 65 MN/m, ballast 137.75 MN/m,
    # subgrade 77.5 MN/m, sleepers 0.6 m apart, rail EI = 2.059e11 Pa × 3.217e-5 m⁴. A beam on
    # an elastic foundation k_f = k_seat/a takes a point load on 2k_f/β, β = (k_f/4EI)^¼
    # (Hetényi 1946, §2): 81.3 MN/m here, on 2/(β·a) = 2.89 seats.
    seat = 1.0 / (1.0 / 6.5e7 + 1.0 / 1.3775e8 + 1.0 / 7.75e7)
    foundation = seat / 0.6
    beta = (foundation / (4.0 * 2.059e11 * 3.217e-5)) ** 0.25
    support = vehicle_config.track_support('zhai_2004')
    assert static_stiffness_n_per_m(support.layers) == pytest.approx(2 * foundation / beta,
                                                                     rel=1e-4)
    assert static_stiffness_n_per_m(support.layers) == pytest.approx(81.3e6, rel=1e-3)
    assert [layer.name for layer in support.layers] == ['rail', 'sleeper', 'ballast']
    # the rail mass is the rail's 60.64 kg/m over the length 2/β
    assert support.layers[0].mass_kg == pytest.approx(60.64 * 2 / beta, rel=1e-4)
    assert rail_seats_per_wheel(
        tuple(dataclasses.replace(layer, stiffness_n_per_m=layer.stiffness_n_per_m / 2.89)
              for layer in support.layers),
        sleeper_spacing_m=0.6, rail_bending_stiffness_n_m2=6.624e6) < 2.89 * 1.4


@pytest.mark.parametrize('support', SUPPORTS)
def test_static_sag_is_that_of_springs_in_series(vehicle_config, support):
    # statics: the spring under layer i carries P0 and the weight of the layers above it
    params = vehicle_config.preset('physical', track_support=support)
    static = static_equilibrium(params)
    load = static.contact_load_n[0]
    assert static.contact_load_n == pytest.approx(np.full(8, assemble(params).contact
                                                          .static_load_n), rel=1e-12)
    expected, carried = 0.0, load
    for layer in params.track_support.layers:
        carried += params.gravity_m_per_s2 * layer.mass_kg
        expected += carried / layer.stiffness_n_per_m
    top = params.track_support.layers[0].name
    assert static.sag_m(f'{top}_axle1_left_bounce') == pytest.approx(expected, rel=1e-9)
    # the vehicle sags by the track's sag more than on a rigid track
    rigid = static_equilibrium(vehicle_config.preset('physical'))
    assert static.sag_m('car_bounce') - rigid.sag_m('car_bounce') == pytest.approx(
        expected, rel=1e-6)


@pytest.mark.parametrize('support', SUPPORTS)
def test_the_vehicle_dofs_keep_their_place(vehicle_config, support):
    params = vehicle_config.preset('physical', track_support=support)
    names = dof_names(params)
    layers = params.track_support.layers
    assert names[:DOF_COUNT] == dof_names(vehicle_config.preset('physical'))
    assert len(names) == DOF_COUNT + 8 * len(layers) == len(set(names))
    matrices = assemble(params)
    assert matrices.dof_names == names and matrices.mass.shape == (len(names), len(names))
    # the contact acts on the hub and, opposite, on the rail mass under it
    selection = matrices.contact_selection
    assert selection[0, names.index('hub_axle1_left_bounce')] == 1.0
    assert selection[0, names.index(f'{layers[0].name}_axle1_left_bounce')] == -1.0
    assert np.count_nonzero(selection) == 16
    np.testing.assert_allclose(matrices.stiffness, matrices.stiffness.T, rtol=0, atol=1e-3)
    assert np.linalg.eigvalsh(matrices.stiffness).min() > 0   # the track holds it up


@pytest.mark.parametrize('support', SUPPORTS)
def test_whole_run_equals_the_step_loop_on_a_track_support(vehicle_config, support):
    params = vehicle_config.preset('physical', track_support=support)
    rail = 1e-5 * np.cumsum(np.random.default_rng(4).normal(size=(3000, 8)), axis=0)
    whole, stepped = (VehicleSimulator(params=params, settings=vehicle_config.simulation)
                      for _ in range(2))
    run, reference = whole.run(rail), run_step_by_step(stepped, rail)
    np.testing.assert_allclose(run.hub_acceleration_m_per_s2,
                               reference.hub_acceleration_m_per_s2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.contact_force_n, reference.contact_force_n, rtol=0, atol=1e-6)
    np.testing.assert_allclose(whole.displacement, stepped.displacement, rtol=0, atol=1e-12)
    assert whole.displacement.size == len(dof_names(params))


@pytest.mark.parametrize('support, depth_m', [('jenkins_1974', 2e-3), ('zhai_2004', 5e-3)])
def test_hertz_on_a_track_support_against_an_implicit_ode_solver(vehicle_config, support,
                                                                 depth_m):
    # as test_hertz.py on a rigid track: scipy's Radau on the same nonlinear ODE, through
    # loss of contact and impact (the softer track needs a deeper dip to lose contact)
    settings = vehicle_config.scheme('hertz')
    params = vehicle_config.preset('physical', track_support=support)
    rail = kernel(settings.rail_reconstruction)
    wheels = dip_wheel_samples(params, rail, depth_m, 130)
    simulator = VehicleSimulator(params=params, settings=settings)
    simulator.start_on_rail(wheels[0])
    result = simulator.run(wheels[1:])
    accel, force = hertz_reference(simulator.matrices, rail, wheels, settings.output_step_s)
    compared = slice(0, 120)
    static = simulator.matrices.contact.static_load_n
    force_error, accel_error = errors_against(result, accel, force, compared=compared,
                                              static_load_n=static)
    assert force_error < 0.02 and accel_error < 0.01, (force_error, accel_error)
    assert result.contact_lost[compared].any() and force.max() > 3 * static


def test_a_simulator_keeps_its_track_support(vehicle_config):
    simulator = VehicleSimulator(params=vehicle_config.preset('physical'),
                                 settings=vehicle_config.simulation)
    other = simulator.compile(vehicle_config.preset('physical', track_support='zhai_2004'))
    with pytest.raises(ParameterRangeError, match='track support is fixed'):
        simulator.install(other)


def _config_with(tmp_path, **supports):
    data = yaml.safe_load(config_path('vehicle.yaml').read_text())
    data['track_supports'].update(supports)
    path = tmp_path / 'vehicle.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('entry, reason', [
    ([], 'must be a mapping'),
    ({'layers': [{'name': 'rail', 'mass_kg': -1.0, 'stiffness_n_per_m': 1e8,
                  'damping_n_s_per_m': 0.0}]}, 'mass_kg: must be > 0'),
    ({'layers': [{'name': 'hub', 'mass_kg': 1.0, 'stiffness_n_per_m': 1e8,
                  'damping_n_s_per_m': 0.0}]}, 'other than hub'),
    ({'layers': [{'name': 'rail', 'mass_kg': 1.0, 'stiffness_n_per_m': 1e8}]},
     'damping_n_s_per_m: missing key'),
    ({'layers': [], 'spread': {'sleeper_spacing_m': 0.6, 'rail_bending_stiffness_n_m2': 1e6}},
     'needs layers'),
    ({'layers': [], 'colour': 'grey'}, 'colour: unknown key'),
])
def test_a_bad_track_support_is_one_line(tmp_path, entry, reason):
    path = _config_with(tmp_path, bad=entry)
    with pytest.raises(ConfigError) as error:
        load_vehicle_config(path)
    message = str(error.value)
    assert '\n' not in message and 'track_supports.bad' in message and reason in message


def test_a_vehicle_file_without_track_supports_runs_on_the_rigid_track(tmp_path):
    # version 0.1's vehicle.yaml had neither key
    data = yaml.safe_load(config_path('vehicle.yaml').read_text())
    del data['track_supports'], data['default_track_support']
    path = tmp_path / 'vehicle.yaml'
    path.write_text(yaml.safe_dump(data))
    config = load_vehicle_config(path)
    assert config.preset().track_support is None and list(config.track_supports) == ['rigid']


def test_an_unknown_track_support_lists_the_known(vehicle_config):
    with pytest.raises(ConfigError, match='jenkins_1974.*rigid.*zhai_2004'):
        vehicle_config.preset('physical', track_support='concrete_slab')
    assert vehicle_config.preset('physical').track_support is None   # the default: rigid
