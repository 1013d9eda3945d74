"""The vehicle on a stream of front-axle samples (railvib_ros.model.follower): a lock-step
chunk pushed at once gives the steps that pushing it step by step gives."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.model.follower import TrackFollower
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reference import CosineDip
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m


def _follower() -> TrackFollower:
    config = load_vehicle_config()
    params = config.preset()
    simulator = VehicleSimulator(params=params, settings=config.settings())
    return TrackFollower(simulator, trailing_distances_m(params))


def _rows(count: int, start: int, rng: np.random.Generator) -> list[list[float]]:
    # a rail in motion (not at rest at its first sample: the segment fades in), a sample
    # bridged now and then
    positions = 0.05 * (start + np.arange(count))
    left = 1e-3 * np.sin(positions) + 2e-4
    right = 1e-3 * np.cos(1.7 * positions)
    bridged = (rng.random(count) < 0.02).astype(float)
    return [[p, a, b, f] for p, a, b, f in zip(positions, left, right, bridged)]


@pytest.mark.parametrize('chunk', [7, 20])
def test_a_chunk_at_once_equals_step_by_step(chunk):
    rng = np.random.default_rng(1)
    # two segments (the second begins at 1500 steps, on a moved stream), each faded in
    segments = [_rows(1500, 0, rng), _rows(1200, 4000, rng)]
    one_by_one, chunked = _follower(), _follower()
    expected, steps = [], []
    for rows in segments:
        for index, row in enumerate(rows):
            expected += one_by_one.push([row], new_segment=index == 0, starved=index == 300)
        for begin in range(0, len(rows), chunk):
            part = [[row] for row in rows[begin:begin + chunk]]
            steps += chunked.push_steps(part, new_segment=begin == 0,
                                        starved=begin <= 300 < begin + chunk)
    expected += one_by_one.finish_segment()
    steps += chunked.finish_segment()
    assert len(steps) == len(expected) == 2700
    assert [s.step_index for s in steps] == [s.step_index for s in expected]
    assert [s.segment for s in steps] == [s.segment for s in expected]
    assert [s.bridged for s in steps] == [s.bridged for s in expected]
    assert sum(s.bridged for s in steps) > 1000  # the fades (500 steps each) and the bridges
    # the chunk flags the first of its steps as starved; step by step flags step 301
    assert [s.step_index for s in steps if s.starved] == [
        s.step_index - (300 % chunk) for s in expected if s.starved]
    # a chunk is computed as a whole (VehicleSimulator.run): the step loop's outputs to its
    # own rounding (< 1e-9 m/s², 2e-11 here)
    np.testing.assert_allclose(
        [s.result.hub_acceleration_m_per_s2 for s in steps],
        [s.result.hub_acceleration_m_per_s2 for s in expected], rtol=0, atol=1e-9)


def test_a_wheel_flat_acts_once_a_turn_on_its_wheel_as_offline():
    # a fresh 60 mm flat on axle2_right at 10 m/s (1 kHz samples): the force under that wheel
    # dips once per turn, 2πR/v apart, and the response to the flat (the model is linear) is
    # the offline one (axle_rail_inputs with the same flat) to rounding
    from railvib_ros.model.batch import axle_rail_inputs
    from railvib_ros.model.assembly import WHEEL_NAMES
    from railvib_ros.model.wheel_flats import WheelFlat

    config = load_vehicle_config()
    params = config.preset()
    # the smooth (rounded) shape: its peak response is the same every turn at 1 kHz samples
    flat = WheelFlat(wheel='axle2_right', length_m=0.06, wheel_radius_m=params.wheel_radius_m,
                     start_m=0.5, shape='rounded')
    speed, count = 10.0, 2000      # 0.01 m per 1 ms sample
    rows = [[0.01 * (index + 1), 0.0, 0.0, 0.0] for index in range(count)]

    def followed(flats) -> np.ndarray:
        simulator = VehicleSimulator(params=params, settings=config.settings())
        follower = TrackFollower(simulator, trailing_distances_m(params), wheel_flats=flats)
        steps = follower.push_steps([[row] for row in rows]) + follower.finish_segment()
        return np.array([s.result.contact_force_n for s in steps])

    class Level:
        @staticmethod
        def evaluate_uniform_many(starts_m, count, step_m):
            starts = np.asarray(starts_m)
            heights = np.zeros((starts.size, count, 2))
            return starts[:, None] + np.arange(count) * step_m, heights

    def offline(flats) -> np.ndarray:
        rail = axle_rail_inputs(Level(), trailing_m=trailing_distances_m(params),
                                step_count=count, substeps=1, sample_step_m=0.01,
                                wheel_flats=flats)
        simulator = VehicleSimulator(params=params, settings=config.settings())
        simulator.start_on_rail(rail[0, 0])
        return simulator.run(rail).contact_force_n

    response = followed([flat]) - followed([])
    np.testing.assert_allclose(response, offline([flat]) - offline([]), rtol=0, atol=1e-6)
    wheel = WHEEL_NAMES.index('axle2_right')
    peaks = np.abs(response).max(axis=0)
    assert peaks.argmax() == wheel
    assert np.delete(peaks, [wheel, wheel - 1]).max() < 0.01 * peaks[wheel]  # other axles
    turn_steps = 2 * np.pi * params.wheel_radius_m / (speed * config.settings().output_step_s)
    strong = np.flatnonzero(np.abs(response[:, wheel]) > 0.5 * peaks[wheel])
    hits = strong[np.r_[True, np.diff(strong) > turn_steps / 2]]   # the first of each turn
    assert len(hits) == 7 and hits[0] == pytest.approx(flat.start_m / 0.01, abs=6)
    np.testing.assert_allclose(np.diff(hits), turn_steps, atol=2)


def test_after_a_stream_end_every_sample_was_a_step_and_the_next_begin_a_segment():
    # N samples, N steps: the last ones on the rail continued past the end, flagged bridged
    follower = _follower()
    rows = _rows(600, 0, np.random.default_rng(2))
    steps = follower.push_steps([[row] for row in rows], new_segment=True)
    lookahead = follower.simulator.lookahead_steps
    assert len(steps) == 600 - lookahead
    steps += follower.finish_segment()
    assert [s.step_index for s in steps] == list(range(1, 601))
    assert all(s.bridged for s in steps[-lookahead:])
    after = follower.push_steps([[row] for row in _rows(100, 2000, np.random.default_rng(3))])
    assert {s.segment for s in after} == {1} and after[0].step_index == 601


def _followed_hertz(rows: np.ndarray, *, flats=()) -> tuple[np.ndarray, np.ndarray, float]:
    """Hertz contact on the physical preset over stream ``rows`` (steps, per_step, 4), with
    ``flats``: the contact forces, the under_sampled flags and P0."""
    config = load_vehicle_config()
    params = config.preset('physical')
    per_step = rows.shape[1]
    simulator = VehicleSimulator(params=params, settings=config.settings(
        scheme='hertz', substeps=per_step), input_samples_per_step=per_step)
    follower = TrackFollower(simulator, trailing_distances_m(params), wheel_flats=flats)
    followed = follower.push_steps(rows.tolist()) + follower.finish_segment()
    return (np.array([s.result.contact_force_n for s in followed]),
            np.array([s.under_sampled for s in followed]),
            simulator.matrices.contact.static_load_n)


def test_the_under_sampled_flag_marks_every_impact_step_off_by_2_percent_of_p0():
    # Hertz contact over cosine dips at 80 km/h, fed the default 1 kHz stream, against the
    # same stream at 10 samples a step (test_hertz.py: within 0.1 % of P0 of Radau on the
    # continuous dip): where 1 kHz samples cannot carry the impact the steps are flagged, and
    # every step not flagged is within 2 % of P0 (vehicle.yaml, under_sampled_*). 500 steps:
    # the front and second axles over the dip, and the response after them
    steps = 500
    for depth_m, off_p0 in ((2e-3, 3.0), (0.5e-3, 0.05), (0.1e-3, 0.01)):
        force, flagged, static_n = _followed_hertz(CosineDip(depth_m).front_axle_rows(steps))
        truth, truth_flagged, _ = _followed_hertz(CosineDip(depth_m).front_axle_rows(steps, 10))
        error_p0 = np.abs(force - truth).max(axis=1) / static_n
        assert error_p0.max() > off_p0, (depth_m, error_p0.max())  # the error guarded
        assert error_p0[~flagged].max() < 0.02, (depth_m, error_p0[~flagged].max())
        assert flagged.any() == (depth_m > 0.1e-3), depth_m  # 0.1 mm: 1.3 % at most
        assert not truth_flagged.any()                        # 10 kHz carries it


def test_the_default_track_at_1_khz_is_not_under_sampled():
    # the default track (FRA class 5, its speed) at the default 1 kHz: |Δ⁴r| 4.2 µm at most,
    # below the 12 µm limit; the shortest wavelength there is well resolved
    from railvib_ros.track.presets import load_track_config
    from railvib_ros.track.synthesis import RailProfileSynthesizer

    preset = load_track_config().preset(None)
    synthesizer = RailProfileSynthesizer.from_preset(preset)
    positions = preset.speed_m_per_s * 1e-3 * np.arange(1, 5001)
    left, right = synthesizer.evaluate(positions)
    follower = _follower()
    followed = follower.push_steps([[[x, a, b, 0.0]] for x, a, b in zip(positions, left, right)])
    assert len(followed) > 4900 and not any(s.under_sampled for s in followed)


def _followed_defect(per_step: int, speed_m_per_s: float, *, joint=None, flat=None,
                     steps: int = 200) -> tuple[np.ndarray, np.ndarray, float]:
    # a dipped joint at 1 m or a flat first met 1 m in, per_step samples a step; the flat's
    # start shifted by a sample so that it is met at the same time at every rate (distance
    # rolled counts from the first sample, one sample interval in)
    import dataclasses

    interval_m = speed_m_per_s * 1e-3 / per_step
    positions = interval_m * np.arange(1, steps * per_step + 1)
    heights = joint.heights(positions) if joint else 0.0 * positions
    rows = np.column_stack([positions, heights, heights, 0.0 * positions])
    flats = [dataclasses.replace(flat, start_m=flat.start_m - interval_m)] if flat else []
    return _followed_hertz(rows.reshape(steps, per_step, 4), flats=flats)


def _continuous_defect_forces(speed_m_per_s: float, steps: int, *, joint=None,
                              flat=None) -> np.ndarray:
    # Radau on the same vehicle over the continuous defect (reference.hertz_reference), the
    # flat met at the time _followed_defect's is
    from railvib_ros.model.assembly import assemble
    from railvib_ros.model.reconstruction import kernel
    from railvib_ros.model.reference import continuous_wheel_rail, hertz_reference

    config = load_vehicle_config()
    params = config.preset('physical')
    rail = joint.heights if joint else np.zeros_like
    rail_m = continuous_wheel_rail(params, speed_m_per_s, left_m=rail, right_m=rail,
                                   flats=[flat] if flat else [])
    _, force = hertz_reference(assemble(params), kernel(config.simulation.rail_reconstruction),
                               np.zeros((steps + 1, 8)), config.simulation.output_step_s,
                               rail_m=rail_m)
    return force


@pytest.mark.parametrize('case, speed_m_per_s, flagged', [
    ('joint 4 mrad', 22.22, False),      # fra_class_6_joint's: 0.38 % of P0 off, |Δ⁴r| 17 µm
    ('joint 7 mrad', 33.3, False),       # 1.5 % of P0 off: the largest unflagged error seen
    ('joint 10 mrad', 33.3, True),       # 3.0 % of P0 off, 37 µm
    ('fresh flat 20 mm', 11.1, True),    # 5.1 % of P0 off, 44 µm
    ('rounded flat 50 mm', 22.22, False),  # 0.31 % of P0 off (a smooth shape)
])
def test_at_10_samples_a_step_the_flag_marks_impacts_off_by_2_percent_of_p0(
        case, speed_m_per_s, flagged):
    # the stream at the sub-step rate against scipy's Radau on the continuous joint or flat
    # (no samples; 40 samples a step come within 0.2-0.23 % of P0 of it): a sharp kink still
    # needs more than 10
    from railvib_ros.model.wheel_flats import WheelFlat
    from railvib_ros.track.defects import DippedJoint

    radius_m = load_vehicle_config().preset('physical').wheel_radius_m
    defect = {
        'joint 4 mrad': {'joint': DippedJoint(position_m=1.0, total_angle_rad=0.004,
                                              length_m=1.0)},
        'joint 7 mrad': {'joint': DippedJoint(position_m=1.0, total_angle_rad=0.007,
                                              length_m=1.0)},
        'joint 10 mrad': {'joint': DippedJoint(position_m=1.0, total_angle_rad=0.01,
                                               length_m=1.0)},
        'fresh flat 20 mm': {'flat': WheelFlat(wheel='axle1_left', length_m=0.02,
                                               wheel_radius_m=radius_m, start_m=1.0)},
        'rounded flat 50 mm': {'flat': WheelFlat(wheel='axle1_left', length_m=0.05,
                                                 wheel_radius_m=radius_m, start_m=1.0,
                                                 shape='rounded')},
    }[case]
    force, marked, static_n = _followed_defect(10, speed_m_per_s, **defect)
    truth = _continuous_defect_forces(speed_m_per_s, len(force), **defect)
    compared = slice(0, len(force) - 10)     # the run's end continues the rail: not compared
    error_p0 = np.abs(force - truth)[compared].max(axis=1) / static_n
    assert marked.any() == flagged, error_p0.max()
    assert (error_p0.max() > 0.02) == flagged, error_p0.max()


def test_a_segment_fades_in_smoothly_at_10_samples_a_step():
    # a simulator joining a running stream at the sub-step rate (impacts:=true after a
    # restart) starts at rest on a rail in motion, which fades in over 0.5 s: sample by
    # sample, not in steps of a 1 ms step (those kinked the rail every step: 1270 steps were
    # flagged under_sampled after a kill -9 and restart on fra_class_6_joint)
    config = load_vehicle_config()
    params = config.preset()
    simulator = VehicleSimulator(params=params, settings=config.settings(),
                                 input_samples_per_step=10)
    follower = TrackFollower(simulator, trailing_distances_m(params))
    positions = 2e-3 * np.arange(1, 1001 * 10)
    left = 1e-2 * np.sin(2 * np.pi * positions / 20.0 + 1.0)   # 10 mm, 20 m wavelength
    rows = np.column_stack([positions, left, -left, 0.0 * left])[:10000].reshape(1000, 10, 4)
    steps = follower.push_steps(rows.tolist())
    assert sum(step.bridged for step in steps) >= 490          # the fade's 500 steps
    assert not any(step.under_sampled for step in steps)


@pytest.mark.parametrize('chunk', [1, 7, 50, 300])
def test_the_flag_reaches_as_far_as_the_reconstruction_however_the_steps_are_pushed(chunk):
    # a 1 mm rail step at sample 180 (step 181, its end): the samples whose 4th difference
    # has it are 180-183 (steps 181-184), the steps they reach begin the reconstruction's
    # look-ahead (7 samples) before the first and end the hold (0.25 s) after the last; the
    # same flags pushed one by one or in chunks (the node takes up to 50 or 100 steps a wake)
    follower = _follower()
    # 2 mm a sample: the second axle (2.5 m behind) meets the step after the run's 600
    rows = [[0.002 * (index + 1), 1e-3 * (index >= 180), 0.0, 0.0] for index in range(600)]
    steps = []
    for begin in range(0, len(rows), chunk):
        steps += follower.push_steps([[row] for row in rows[begin:begin + chunk]])
    steps += follower.finish_segment()
    flagged = [step.step_index for step in steps if step.under_sampled]
    lookahead = follower.simulator.lookahead_steps
    hold = 250
    assert flagged == list(range(181 - lookahead, 184 + hold + 1))
