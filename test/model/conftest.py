"""Fixtures for the model tests: the package's own vehicle config, read once."""
from __future__ import annotations

import pytest

from railvib_ros.model.parameters import SimulationSettings, VehicleParameters
from railvib_ros.model.presets import load_vehicle_config, VehicleConfig


@pytest.fixture(scope='session')
def vehicle_config() -> VehicleConfig:
    return load_vehicle_config()


@pytest.fixture(scope='session')
def physical(vehicle_config: VehicleConfig) -> VehicleParameters:
    return vehicle_config.preset('physical')


@pytest.fixture(scope='session')
def settings(vehicle_config: VehicleConfig) -> SimulationSettings:
    return vehicle_config.simulation


@pytest.fixture(scope='session')
def hertz_settings(vehicle_config: VehicleConfig) -> SimulationSettings:
    return vehicle_config.scheme('hertz')
