"""The vehicle model: 25 DOFs on elastic wheels, stepped on rail heights (pure core, no ROS).

Typical use::

    from railvib_ros.model import VehicleSimulator, load_vehicle_config

    config = load_vehicle_config()
    simulator = VehicleSimulator(params=config.preset(), settings=config.simulation)
    run = simulator.run(rail_heights_m)              # (N, 8) rail under the wheels, m
    run.hub_acceleration_m_per_s2, run.contact_force_n

The modules hold the rest: assembly (M, K, C), integrator, hertz, reconstruction, reference
(the truth of the tests), filterbank, compiled, ramp, equilibrium.
"""
from __future__ import annotations

import importlib
from typing import Any, TYPE_CHECKING

if TYPE_CHECKING:  # the names, for type checkers; at run time each loads on first use
    from railvib_ros.model.wheels import WHEEL_NAMES
    from railvib_ros.model.batch import axle_rail_inputs, BatchResult, run_batch
    from railvib_ros.model.follower import FollowedStep, TrackFollower
    from railvib_ros.model.outputs import (
        FLOOR_POINT_NAMES, ModelOutputs, OUTPUT_FIELDS, RunResult, StepResult)
    from railvib_ros.model.parameters import (
        ContactModel, Integrator, SimulationSettings, VehicleParameters)
    from railvib_ros.model.presets import load_vehicle_config, VehicleConfig
    from railvib_ros.model.ramp import ElasticLayerPlan
    from railvib_ros.model.simulator import VehicleSimulator
    from railvib_ros.model.wheel_flats import WheelFlat, wheel_flat_from_text
    from railvib_ros.model.wheel_inputs import trailing_distances_m, wheel_inputs_from_samples

__all__ = [
    'axle_rail_inputs', 'BatchResult', 'ContactModel', 'ElasticLayerPlan', 'FLOOR_POINT_NAMES',
    'FollowedStep', 'Integrator', 'load_vehicle_config', 'ModelOutputs', 'OUTPUT_FIELDS',
    'run_batch', 'RunResult', 'SimulationSettings', 'StepResult', 'trailing_distances_m',
    'TrackFollower', 'VehicleConfig', 'VehicleParameters', 'VehicleSimulator', 'WheelFlat',
    'wheel_flat_from_text', 'WHEEL_NAMES', 'wheel_inputs_from_samples',
]

_HOMES = {
    'axle_rail_inputs': 'railvib_ros.model.batch',
    'BatchResult': 'railvib_ros.model.batch',
    'ContactModel': 'railvib_ros.model.parameters',
    'ElasticLayerPlan': 'railvib_ros.model.ramp',
    'FLOOR_POINT_NAMES': 'railvib_ros.model.outputs',
    'FollowedStep': 'railvib_ros.model.follower',
    'Integrator': 'railvib_ros.model.parameters',
    'load_vehicle_config': 'railvib_ros.model.presets',
    'ModelOutputs': 'railvib_ros.model.outputs',
    'OUTPUT_FIELDS': 'railvib_ros.model.outputs',
    'run_batch': 'railvib_ros.model.batch',
    'RunResult': 'railvib_ros.model.outputs',
    'SimulationSettings': 'railvib_ros.model.parameters',
    'StepResult': 'railvib_ros.model.outputs',
    'TrackFollower': 'railvib_ros.model.follower',
    'trailing_distances_m': 'railvib_ros.model.wheel_inputs',
    'VehicleConfig': 'railvib_ros.model.presets',
    'VehicleParameters': 'railvib_ros.model.parameters',
    'VehicleSimulator': 'railvib_ros.model.simulator',
    'wheel_flat_from_text': 'railvib_ros.model.wheel_flats',
    'wheel_inputs_from_samples': 'railvib_ros.model.wheel_inputs',
    'WHEEL_NAMES': 'railvib_ros.model.wheels',
    'WheelFlat': 'railvib_ros.model.wheel_flats',
}


def __getattr__(name: str) -> Any:
    # importing one module of the model (the wheels, the outputs) does not load all of it
    if name not in _HOMES:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(_HOMES[name]), name)
    globals()[name] = value
    return value
