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

from railvib_ros.model.assembly import WHEEL_NAMES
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
