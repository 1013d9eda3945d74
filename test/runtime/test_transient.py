"""TransientWatch: a live Ks3 change is reported when the hub acceleration after it exceeds the
running peak before it several times over; the offline model gives the transients."""
from __future__ import annotations

import pytest

from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import wheel_inputs_from_samples
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer
from railvib_ros.runtime.transient import TransientWatch

CHANGE_STEP, STEPS = 2000, 3500


def _watched_run(before_n_per_m: float, after_n_per_m: float, ramp_s: float):
    """The default vehicle on the default track; Ks3 changed live at CHANGE_STEP."""
    config = load_vehicle_config()
    params = config.preset().with_elastic_layer(stiffness_n_per_m=before_n_per_m)
    stream = RailProfileSynthesizer.from_preset(load_track_config().preset(None)).stream(
        start_m=0.0)
    _, positions, left, right = stream.next_chunk(STEPS + 10)
    rail = wheel_inputs_from_samples(params, positions, left, right,
                                     kernel=kernel(config.simulation.rail_reconstruction))
    simulator = VehicleSimulator(params=params, settings=config.simulation)
    simulator.start_on_rail(rail[0])
    watch = TransientWatch(step_s=config.simulation.output_step_s)
    found = []
    for index, heights in enumerate(rail):
        if index == CHANGE_STEP:
            simulator.set_elastic_layer(stiffness_n_per_m=after_n_per_m, ramp_s=ramp_s)
            watch.change(ramp_s)
        result = simulator.push(heights)
        if result is not None:
            transient = watch.observe(result.hub_acceleration_m_per_s2)
            found += [transient] if transient else []
    return found


@pytest.mark.parametrize('before, after, ramp_s', [
    (1e2, 1e10, 0.0),   # the extreme step of the declared range, at once: ~1e5 m/s²
    (1e6, 1e8, 0.0),
    (1e2, 1e10, 0.5),   # ramped: much smaller, still ~10x the running peak
])
def test_violent_changes_are_reported(before, after, ramp_s):
    (transient,) = _watched_run(before, after, ramp_s)
    assert transient.ratio > 3.0


@pytest.mark.parametrize('before, after', [(1e8, 2e8), (1e6, 1e8)])
def test_ramped_moderate_changes_are_not(before, after):
    assert _watched_run(before, after, 0.5) == []
