"""Loading config/vehicle.yaml: presets, Table 2, one-line errors, the absurd-sag warning."""
from __future__ import annotations

import logging

import pytest
import yaml

from railvib_ros.config import config_path
from railvib_ros.errors import ConfigError
from railvib_ros.model.presets import load_vehicle_config, logger


def test_package_config_loads(vehicle_config):
    assert set(vehicle_config.presets) >= {'paper_as_printed', 'physical'}
    # paper Table 2: 1.42e3 … 3.62e3 N/m in steps of 0.2e3
    assert vehicle_config.table2_ks3_n_per_m == pytest.approx(
        [1420.0 + 200.0 * i for i in range(12)])
    assert vehicle_config.preset('paper_as_printed').primary_stiffness_n_per_m == 1.87e3


def test_absurd_static_deflection_warns_only_for_as_printed(vehicle_config, caplog):
    # the handler on the module's logger: where launch is imported (launch_testing's pytest
    # plugin) loggers made afterwards do not propagate to the root logger caplog listens on
    logger.addHandler(caplog.handler)
    try:
        with caplog.at_level(logging.WARNING, logger=logger.name):
            vehicle_config.preset('physical')
            vehicle_config.preset('paper_as_printed')
    finally:
        logger.removeHandler(caplog.handler)
    records = {id(record): record for record in caplog.records}.values()  # once, if both
    warnings = [r.getMessage() for r in records if 'absurd' in r.getMessage()]
    assert len(warnings) == 1 and 'paper_as_printed' in warnings[0]
    assert 'secondary' in warnings[0]


def _raw():
    with config_path('vehicle.yaml').open() as stream:
        return yaml.safe_load(stream)


def _edit_physical(data, key, value):
    if value is _DELETE:
        del data['presets']['physical'][key]
    else:
        data['presets']['physical'][key] = value


_DELETE = object()


@pytest.mark.parametrize('key, value, reason', [
    ('car_mass_kg', -1.0, 'must be in [5000.0, 200000.0]'),
    ('primary_stiffness_n_per_m', 0.0, 'must be in [1000.0, 100000000.0]'),
    ('hub_mass_kg', 1e-12, 'must be in [10.0, 2000.0]'),     # started normally in 0.2
    ('elastic_layer_stiffness_n_per_m', 1.0e2,
     "stiffness Ks3 100 N/m is outside the preset's range 1e+07-1e+10 N/m"),
    ('elastic_layer_damping_n_s_per_m', 2.0e7, 'damping Cs3 2e+07'),
    ('elastic_layer_range', {'stiffness_n_per_m': [1.0e10, 1.0e7], 'damping_n_s_per_m': [0, 1]},
     'stiffness_n_per_m: must be [low, high] with 0 <= low <= high'),
    ('elastic_layer_range', {'stiffness_n_per_m': [1.0e7, 1.0e10]}, 'damping_n_s_per_m: missing'),
    ('elastic_layer_range', _DELETE, 'elastic_layer_range: missing key'),
    ('hub_mass_kg', 'heavy', 'must be a number'),
    ('bogie_mass_kg', float('nan'), 'must be finite'),
    ('wheel_radius_m', _DELETE, 'missing key'),
    ('wheel_colour', 'red', 'unknown key'),
    ('poisson_ratio', 0.7, 'must be in [0.25, 0.35]'),
    ('hertz_coefficient', 'guessed', 'must be one of paper, zhai'),
])
def test_bad_preset_gives_one_line_error(tmp_path, key, value, reason):
    data = _raw()
    _edit_physical(data, key, value)
    path = tmp_path / 'vehicle.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as error:
        load_vehicle_config(path)
    message = str(error.value)
    assert '\n' not in message
    assert str(path) in message and key in message and reason in message


def test_bad_simulation_settings_and_yaml(tmp_path):
    data = _raw()
    data['simulation']['contact_model'] = 'magnetic'
    path = tmp_path / 'vehicle.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match='contact_model: must be one of linear, hertz'):
        load_vehicle_config(path)
    path.write_text('presets: [unclosed\n')
    with pytest.raises(ConfigError, match='not valid YAML'):
        load_vehicle_config(path)
    with pytest.raises(ConfigError, match='cannot read'):
        load_vehicle_config(tmp_path / 'missing.yaml')


def test_unknown_preset_lists_known(vehicle_config):
    with pytest.raises(ConfigError, match='known: paper_as_printed, physical'):
        vehicle_config.preset('maglev')


@pytest.mark.parametrize('where, key, value, reason', [
    ('simulation', 'rail_reconstruction', 'cubic',
     'simulation: rail_reconstruction: must be one of linear, quintic_spline'),
    ('simulation', 'hertz_tolerance_n', 0.0, 'hertz_tolerance_n: must be > 0'),
    ('paper', 'integrator', 'runge_kutta', 'schemes.paper: integrator: must be one of'),
    ('paper', 'step_size', 1e-3, 'schemes.paper: step_size: unknown key'),
])
def test_bad_reconstruction_or_scheme_gives_one_line_error(tmp_path, where, key, value,
                                                           reason):
    data = _raw()
    (data['simulation'] if where == 'simulation' else data['schemes'][where])[key] = value
    path = tmp_path / 'vehicle.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as error:
        load_vehicle_config(path)
    assert '\n' not in str(error.value) and reason in str(error.value), str(error.value)


def test_schemes_and_overrides(vehicle_config):
    paper = vehicle_config.scheme('paper')
    assert (paper.integrator.value, paper.substeps, paper.rail_reconstruction.value) == (
        'newmark', 1, 'linear')
    assert vehicle_config.settings(scheme='paper', substeps=10).substeps == 10
    with pytest.raises(ConfigError, match="unknown scheme 'fast' \\(known: hertz, paper\\)"):
        vehicle_config.scheme('fast')
    with pytest.raises(ConfigError, match='rail_reconstruction: unknown value'):
        vehicle_config.settings(rail_reconstruction='cubic')


def test_the_schema_bounds_every_parameter_and_both_presets_are_inside(vehicle_config):
    import dataclasses

    from railvib_ros.model.parameters import VEHICLE_SCHEMA, VehicleParameters

    assert set(VEHICLE_SCHEMA) == {field.name for field in dataclasses.fields(VehicleParameters)
                                   } - {'track_support', 'elastic_layer_range'}
    for name in ('paper_as_printed', 'physical'):
        params = vehicle_config.preset(name)
        layer = params.elastic_layer_range
        assert layer.problem(params.elastic_layer_stiffness_n_per_m,
                             params.elastic_layer_damping_n_s_per_m) is None
    # the physical range holds real resilient wheels, 50-200 kN/mm radial (the source in
    # config/vehicle.yaml), and no layer that sags more than 7.5 mm under its static load
    physical = vehicle_config.preset('physical').elastic_layer_range
    assert physical.problem(5.0e7, None) is None and physical.problem(2.0e8, None) is None
    assert physical.problem(0.99e7, None) and physical.problem(1.01e10, None)


def test_the_physical_car_rolls_like_a_car(vehicle_config):
    # Iwnicki 1999, "The Manchester Benchmarks for Rail Vehicle Simulation" (Vehicle System
    # Dynamics 31 suppl.): car body 32 000 kg, Ixx 5.68e4 kg·m², a radius of gyration about the
    # long axis of 1.33 m; a uniform box 3 m wide and 3.8 m tall has 1.4 m. Table 1's 1.31e6
    # kg·m² on 52 t is 5.0 m (a misprint the physical preset corrects)
    import numpy as np

    physical = vehicle_config.preset('physical')
    benchmark_radius_m = np.sqrt(5.68e4 / 32000.0)
    radius_m = np.sqrt(physical.car_roll_inertia_kg_m2 / physical.car_mass_kg)
    assert radius_m == pytest.approx(benchmark_radius_m, rel=0.01)
    printed = vehicle_config.preset('paper_as_printed')
    assert np.sqrt(printed.car_roll_inertia_kg_m2 / printed.car_mass_kg) > 3 * radius_m
