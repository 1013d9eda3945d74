"""The stepping simulator: equilibrium start, live Ks3 change, contact models, whole runs."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from railvib_ros.errors import ParameterRangeError, SimulatorStateError
from railvib_ros.model.assembly import HUB_DOFS
from railvib_ros.model.batch import axle_rail_inputs
from railvib_ros.model.parameters import ContactModel, Integrator
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.outputs import RunResult
from railvib_ros.model.reference import errors_against, hertz_reference, run_step_by_step
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m, wheel_inputs_from_samples
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer


def _sine(amplitude_m, count, frequency_hz=20.0, step_s=1e-3):
    times = step_s * np.arange(1, count + 1)
    return amplitude_m * np.array([1.0, 0.5] * 4)[None, :] * np.sin(
        2 * np.pi * frequency_hz * times)[:, None]


def _with_contact(settings, hertz_settings, contact):
    return settings if contact is ContactModel.LINEAR else hertz_settings


@pytest.mark.parametrize('contact', list(ContactModel))
def test_flat_track_stays_in_static_equilibrium(physical, settings, hertz_settings, contact):
    sim = VehicleSimulator(params=physical,
                           settings=_with_contact(settings, hertz_settings, contact))
    result = sim.run(np.zeros((20000, 8)))  # 20 s on a level rail
    assert np.max(np.abs(result.hub_acceleration_m_per_s2)) < 1e-9
    np.testing.assert_allclose(result.contact_force_n, 77420.0, rtol=1e-12)  # P0, eq. 16
    assert not result.contact_lost.any()
    assert result.time_s[-1] == pytest.approx(20.0)


def test_live_stiffness_change_keeps_state_continuous(physical, settings):
    rail = _sine(1e-4, 1000)
    rail[450:520] = rail[450]  # level there: the reconstructed rail at step 494 is rail[450]
    sim = VehicleSimulator(params=physical, settings=settings)
    sim.run(rail[:500], flush=False)
    q, v = sim.displacement, sim.velocity
    sim.set_elastic_layer(stiffness_n_per_m=2e8)
    np.testing.assert_array_equal(sim.displacement, q)
    np.testing.assert_array_equal(sim.velocity, v)
    # the acceleration is re-derived from the new equations of motion
    m = sim.matrices
    force = m.contact.tangent_stiffness_n_per_m * (rail[450] - q[HUB_DOFS])
    expected = (m.contact_selection.T @ force - m.suspension_stiffness @ q - m.damping @ v
                ) / np.diag(m.mass)
    np.testing.assert_allclose(sim.acceleration, expected, rtol=1e-9, atol=1e-9)
    changed = sim.run(rail[500:])
    unchanged = VehicleSimulator(params=physical, settings=settings)
    unchanged.run(rail[:500], flush=False)
    baseline = unchanged.run(rail[500:])
    difference = np.abs(changed.hub_acceleration_m_per_s2 - baseline.hub_acceleration_m_per_s2)
    assert difference.max() > 0.01 * np.abs(baseline.hub_acceleration_m_per_s2).max()
    assert sim.params.elastic_layer_stiffness_n_per_m == 2e8


@pytest.mark.parametrize('bad', [0.0, -1.0, float('nan'), float('inf')])
def test_bad_stiffness_is_refused_and_state_kept(physical, settings, bad):
    sim = VehicleSimulator(params=physical, settings=settings)
    sim.run(_sine(1e-4, 100))
    before = sim.displacement
    with pytest.raises(ParameterRangeError, match='stiffness'):
        sim.set_elastic_layer(stiffness_n_per_m=bad)
    np.testing.assert_array_equal(sim.displacement, before)
    assert sim.params == physical


def test_hertz_agrees_with_linear_for_small_irregularity(physical, hertz_settings):
    # 10 µm rail amplitude: relative displacement ≪ δ0 = 75 µm, so the Hertz curve is
    # nearly its tangent; the quadratic term is ~x/(4δ0) of the linear one
    rail = _sine(1e-5, 2000)
    linear = VehicleSimulator(params=physical, settings=dataclasses.replace(
        hertz_settings, contact_model=ContactModel.LINEAR)).run(rail)
    hertz = VehicleSimulator(params=physical, settings=hertz_settings).run(rail)
    scale = np.max(np.abs(linear.hub_acceleration_m_per_s2))
    assert np.max(np.abs(hertz.hub_acceleration_m_per_s2
                         - linear.hub_acceleration_m_per_s2)) < 0.01 * scale
    dynamic = np.max(np.abs(linear.contact_force_n - 77420.0))
    assert np.max(np.abs(hertz.contact_force_n - linear.contact_force_n)) < 0.01 * dynamic


def test_large_dip_makes_wheel_lose_contact(physical, hertz_settings):
    # a 2 mm dip over 10 ms under axle 1 left only (samples 100-109): the hub cannot follow
    # (δ0 = 75 µm), flies, lands with an impact and stays on the rail after; its axle-mate
    # may lift, no other axle's wheels feel it
    rail = np.zeros((300, 8))
    rail[100:110, 0] = -2e-3
    sim = VehicleSimulator(params=physical, settings=hertz_settings)
    result = sim.run(rail)
    lost = result.contact_lost
    assert np.all(result.contact_force_n >= 0.0)
    np.testing.assert_array_equal(result.contact_force_n[lost], 0.0)
    # the reconstruction looks 7 samples ahead: no loss before the rail starts to fall
    first = int(np.argmax(lost[:, 0]))
    assert lost[:, 0].sum() > 10 and 93 <= first <= 101, (first, lost[:, 0].sum())
    assert not lost[:, 2:].any() and not lost[-50:].any()
    static = sim.matrices.contact.static_load_n
    assert result.contact_force_n[:, 0].max() > 5 * static      # an impact, not a ripple
    assert np.all(np.isfinite(result.hub_acceleration_m_per_s2))


def test_newmark_refuses_hertz(physical, settings):
    with pytest.raises(ParameterRangeError, match='integrator exact'):
        VehicleSimulator(params=physical, settings=dataclasses.replace(
            settings, integrator=Integrator.NEWMARK, contact_model=ContactModel.HERTZ))


def test_floor_accelerations_are_those_of_the_rigid_car_body(physical, settings):
    # a rigid car: the floor point x ahead of the centre is at z + x·θ (small angles), so its
    # acceleration is the second time derivative of that height — here by central differences
    # of the displacements, not from the simulator's own accelerations (1.5 Hz at 1 ms: the
    # difference quotient is exact to (ωh)²/12 ≈ 1e-5 relative)
    sim = VehicleSimulator(params=physical, settings=settings)
    times = 1e-3 * np.arange(1, 3001)
    # the rear bogie's wheels a quarter period behind the front ones: the car pitches too
    # (1 - cos: every rail starts level and at rest, no step into the first sample)
    delay_s = np.repeat([0.0, 0.0, 1 / 6, 1 / 6], 2)
    late = np.clip(times[:, None] - delay_s[None, :], 0.0, None)
    rail = 1e-3 * (1.0 - np.cos(2 * np.pi * 1.5 * late))
    heights, floors = [], []
    l2 = physical.bogie_half_spacing_m
    for row in rail:
        result = sim.push(row)
        if result is None:
            continue
        bounce, pitch = sim.displacement[:2]
        heights.append([bounce + l2 * pitch, bounce, bounce - l2 * pitch])
        floors.append(result.floor_acceleration_m_per_s2)
    heights, floors = np.array(heights), np.array(floors)
    second_difference = (heights[2:] - 2 * heights[1:-1] + heights[:-2]) / 1e-3 ** 2
    scale = np.abs(floors).max()
    assert scale > 1e-3  # the car moves
    np.testing.assert_allclose(floors[1:-1], second_difference, rtol=0, atol=1e-4 * scale)
    # front and rear differ: pitch is in it
    assert np.abs(floors[:, 0] - floors[:, 2]).max() > 1e-2 * scale


@pytest.mark.parametrize('contact', list(ContactModel))
def test_start_on_rail_is_static_equilibrium(physical, settings, hertz_settings, contact):
    # a rail 1 mm up on the left, 0.4 mm on the right, everywhere: the vehicle starts at rest
    # on it and stays there; the contact forces are P0 (the car rolls slightly, the loads
    # stay equal by symmetry of the two sides' stiffnesses)
    rail = np.array([1e-3, 4e-4] * 4)
    sim = VehicleSimulator(params=physical,
                           settings=_with_contact(settings, hertz_settings, contact))
    sim.start_on_rail(rail)
    result = sim.run(np.tile(rail, (2000, 1)))
    assert np.max(np.abs(result.hub_acceleration_m_per_s2)) < 1e-6
    np.testing.assert_allclose(result.contact_force_n, 77420.0, rtol=1e-9)
    assert sim.displacement[HUB_DOFS][0] == pytest.approx(1e-3, rel=1e-6)
    with pytest.raises(SimulatorStateError, match='before the first push'):
        sim.start_on_rail(rail)


def test_a_ramped_stiffness_change_shows_no_switching_transient(physical, settings):
    # Ks3 1e8 -> 2e8 N/m half-way through 4 s of the default track: as a step the switch
    # itself rings the hub modes (ΔKs3 times the layer's dynamic deflection, at once); over
    # a 0.5 s ramp the hub accelerations stay within those of runs at either stiffness
    track = load_track_config().preset()
    _, positions, left, right = RailProfileSynthesizer.from_preset(track).stream(
        start_m=0.0).next_chunk(4000)
    rail = wheel_inputs_from_samples(physical, positions, left, right,
                                     kernel=kernel(settings.rail_reconstruction))

    def run(first, then=None, ramp_s=0.0):
        sim = VehicleSimulator(params=physical.with_elastic_layer(stiffness_n_per_m=first),
                               settings=settings)
        sim.start_on_rail(rail[0])
        before = sim.run(rail[:2000], flush=False).hub_acceleration_m_per_s2
        if then is not None:
            sim.set_elastic_layer(stiffness_n_per_m=then, ramp_s=ramp_s)
        after = sim.run(rail[2000:]).hub_acceleration_m_per_s2
        if then is not None:
            assert sim.params.elastic_layer_stiffness_n_per_m == then
        return np.abs(np.vstack([before, after])[1990:2700]).max()

    unchanged = max(run(1e8), run(2e8))
    assert run(1e8, 2e8, ramp_s=0.5) < 1.2 * unchanged
    assert run(1e8, 2e8) > 2.0 * unchanged


def test_a_ramp_goes_in_stages(physical, settings):
    sim = VehicleSimulator(params=physical, settings=settings)
    stage = int(round(settings.elastic_layer_ramp_stage_s / settings.output_step_s))
    plan = sim.plan_elastic_layer(stiffness_n_per_m=4e8, ramp_s=4 * stage * 1e-3)
    stiffness = [model.params.elastic_layer_stiffness_n_per_m for model in plan.models]
    # four stages of elastic_layer_ramp_stage_s: 1e8 × 4^(1/4), …, 4e8
    np.testing.assert_allclose(stiffness, 1e8 * 4.0 ** (np.arange(1, 5) / 4), rtol=1e-12)
    sim.run(np.zeros((20, 8)), flush=False)    # past the look-ahead: one step per push
    sim.apply(plan)
    seen = []
    for _ in range(5 * stage):
        seen.append(sim.push(np.zeros(8)) and sim.params.elastic_layer_stiffness_n_per_m)
    # the effective Ks3 moves every step, through each stage's value at the stage's end
    ramp = 4 * stage
    assert np.all(np.diff(seen[:ramp]) > 0) and np.all(np.diff(seen[ramp - 1:]) == 0)
    np.testing.assert_allclose(seen[stage - 1:ramp:stage], stiffness, rtol=1e-12)
    assert seen[-1] == 4e8 and sim.params.elastic_layer_stiffness_n_per_m == 4e8
    with pytest.raises(ParameterRangeError, match='ramp'):
        sim.plan_elastic_layer(stiffness_n_per_m=2e8, ramp_s=-1.0)


# whole runs (linear contact) against the step loop: hub and floor accelerations to 1e-9 m/s²,
# contact forces to 1e-9 kN, the state to 1e-12 m and m/s (1e-9 m/s² for q̈), the sample
# buffer, step index and time exactly — on the default track, whose long wavelengths lift
# the vehicle by centimetres (the step loop is itself ~5e-10 m/s² from an extended-precision
# run there, test_filterbank.py)
def _track_rail(params, steps, per_step=1):
    track = load_track_config().preset()
    rail = axle_rail_inputs(RailProfileSynthesizer.from_preset(track),
                            trailing_m=trailing_distances_m(params), step_count=steps,
                            substeps=per_step, sample_step_m=track.step_m / per_step)
    return rail[:, 0] if per_step == 1 else rail


def _assert_runs_equal(whole, stepped):
    np.testing.assert_array_equal(whole.time_s, stepped.time_s)
    np.testing.assert_allclose(whole.hub_acceleration_m_per_s2,
                               stepped.hub_acceleration_m_per_s2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(whole.floor_acceleration_m_per_s2,
                               stepped.floor_acceleration_m_per_s2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(whole.contact_force_n, stepped.contact_force_n, rtol=0,
                               atol=1e-6)
    np.testing.assert_array_equal(whole.contact_lost, stepped.contact_lost)


def _assert_simulators_equal(whole, stepped):
    np.testing.assert_allclose(whole.displacement, stepped.displacement, rtol=0, atol=1e-12)
    np.testing.assert_allclose(whole.velocity, stepped.velocity, rtol=0, atol=1e-12)
    np.testing.assert_allclose(whole.acceleration, stepped.acceleration, rtol=0, atol=1e-9)
    assert (whole.step_index, whole.time_s) == (stepped.step_index, stepped.time_s)
    assert whole._sample_count == stepped._sample_count and whole._pushed == stepped._pushed
    np.testing.assert_array_equal(whole._samples[:whole._sample_count],
                                  stepped._samples[:stepped._sample_count])
    np.testing.assert_allclose(whole._last_rail, stepped._last_rail, rtol=0, atol=1e-15)


@pytest.mark.parametrize('integrator, substeps, per_step', [
    (Integrator.EXACT, 1, 1), (Integrator.EXACT, 10, 10), (Integrator.NEWMARK, 1, 1),
    (Integrator.NEWMARK, 10, 1), (Integrator.NEWMARK, 10, 10)])
@pytest.mark.parametrize('flush', [True, False])
def test_whole_run_equals_the_step_loop(physical, settings, integrator, substeps, per_step,
                                        flush):
    settings = dataclasses.replace(settings, integrator=integrator, substeps=substeps)
    rail = _track_rail(physical, 10000, per_step)          # 10 s
    whole, stepped = (VehicleSimulator(params=physical, settings=settings,
                                       input_samples_per_step=per_step) for _ in range(2))
    _assert_runs_equal(whole.run(rail, flush=flush),
                       run_step_by_step(stepped, rail, flush=flush))
    assert np.abs(rail).max() > 0.02
    assert whole._bank is not None and stepped._bank is None   # the two paths were taken
    _assert_simulators_equal(whole, stepped)
    if not flush:   # the stream goes on: a push, then another run, continue identically
        more = _track_rail(physical, 10500, per_step)[10000:]
        first, reference = whole.push(more[0]), stepped.push(more[0])
        np.testing.assert_allclose(first.hub_acceleration_m_per_s2,
                                   reference.hub_acceleration_m_per_s2, rtol=0, atol=1e-9)
        _assert_runs_equal(whole.run(more[1:]), run_step_by_step(stepped, more[1:]))
        _assert_simulators_equal(whole, stepped)


@pytest.mark.parametrize('integrator', [Integrator.EXACT, Integrator.NEWMARK])
@pytest.mark.parametrize('ramp_s', [0.0, 0.2, 1.5])
def test_whole_runs_across_a_stiffness_change_equal_the_step_loop(physical, settings,
                                                                  integrator, ramp_s):
    # 1.5 s of ramp outlasts the second run's first second: its steps are pushed, the rest
    # (after the ramp, or all of it at once) run as a whole on the new stiffness
    settings = dataclasses.replace(settings, integrator=integrator)
    rail = _track_rail(physical, 4000)
    whole, stepped = (VehicleSimulator(params=physical, settings=settings) for _ in range(2))
    for simulator, run in ((whole, VehicleSimulator.run), (stepped, run_step_by_step)):
        simulator.start_on_rail(rail[0])
        run(simulator, rail[:1000], flush=False)
        simulator.set_elastic_layer(stiffness_n_per_m=2e8, damping_n_s_per_m=3e4,
                                    ramp_s=ramp_s)
    _assert_runs_equal(whole.run(rail[1000:2000], flush=False),
                       run_step_by_step(stepped, rail[1000:2000], flush=False))
    _assert_runs_equal(whole.run(rail[2000:]), run_step_by_step(stepped, rail[2000:]))
    _assert_simulators_equal(whole, stepped)
    assert whole.params.elastic_layer_stiffness_n_per_m == 2e8


def test_a_run_split_in_parts_equals_one_run(physical, settings):
    rail = _track_rail(physical, 3000, 10)
    one, parts = (VehicleSimulator(params=physical, settings=dataclasses.replace(
        settings, substeps=10), input_samples_per_step=10) for _ in range(2))
    whole = one.run(rail)
    pieces = [parts.run(rail[:3], flush=False), parts.run(rail[3:1700], flush=False),
              parts.run(rail[1700:1700], flush=False), parts.run(rail[1700:])]
    _assert_runs_equal(whole, RunResult.joined(pieces))
    _assert_simulators_equal(one, parts)


def test_a_hertz_run_agrees_with_an_implicit_ode_solver(physical, hertz_settings):
    # a 0.3 mm, 40 Hz rail unloads the wheels to ~0 N (the force swings by ~P0): the run (its
    # steps pushed one by one, Hertz contact being nonlinear) against scipy's Radau on the same
    # continuous rail; measured 2.3e-4 P0 and 2.7e-4 RMS (Radau at rtol 1e-6 is ~1e-7 off)
    rail = _sine(3e-4, 100, frequency_hz=40.0)
    simulator = VehicleSimulator(params=physical, settings=hertz_settings)
    run = simulator.run(rail)
    accel, force = hertz_reference(simulator.matrices, kernel(hertz_settings.rail_reconstruction),
                                   np.vstack([np.zeros(8), rail]), hertz_settings.output_step_s,
                                   rtol=1e-6)
    compared = slice(0, 90)           # the run's end continues the rail: not compared
    static = simulator.matrices.contact.static_load_n
    assert np.abs(force[compared] - static).max() > 0.9 * static
    force_error, accel_error = errors_against(run, accel, force, compared=compared,
                                              static_load_n=static)
    assert force_error < 2e-3 and accel_error < 2e-3, (force_error, accel_error)
    assert simulator.substeps_taken > len(rail)   # refined where the contact is nonlinear


def test_a_change_at_once_during_a_ramp_reports_the_installed_parameters(physical, settings):
    # a blended step's effective Ks3 is reported until the ramp moves on; a change at once
    # replaces the ramp, and from then on the installed values are the ones in effect
    sim = VehicleSimulator(params=physical, settings=settings)
    sim.run(np.zeros((20, 8)), flush=False)
    sim.set_elastic_layer(stiffness_n_per_m=4e8, ramp_s=1.0)
    sim.push(np.zeros(8))
    assert 1e8 < sim.params.elastic_layer_stiffness_n_per_m < 4e8
    sim.set_elastic_layer(stiffness_n_per_m=3e8)
    assert sim.params.elastic_layer_stiffness_n_per_m == 3e8
    sim.push(np.zeros(8))
    assert sim.params.elastic_layer_stiffness_n_per_m == 3e8
