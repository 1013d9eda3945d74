"""railvib_ros.runtime.simulator: the simulator node's pacing, stamps, records and counters,
driven without ROS on an injected clock (config/nodes.yaml's defaults unless said)."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from railvib_ros.errors import ParameterRangeError
from railvib_ros.nodes.parameters import node_defaults
from railvib_ros.protocol.flow import OUTPUT_WINDOW_STEPS, ProgressBook, recorder_report
from railvib_ros.protocol.graph import SIMULATOR_NODE
from railvib_ros.protocol.step_record import decode_records, STEP_FIELDS
from railvib_ros.runtime.simulator import build_runtime, load_model

STEP_S = 0.001


def test_real_time_steps_once_per_output_step_of_the_clock(runtime_factory, chunk_messages,
                                                           feed):
    runtime, ports, clock = runtime_factory()
    start_s = clock()
    feed(runtime, chunk_messages(20))
    steps = [step.step_index for step in ports.steps]
    assert steps == list(range(1, len(steps) + 1))
    # the schedule's deadlines: one sample's step each STEP_S of the (fake) wall clock
    assert clock() - start_s == pytest.approx(200 * STEP_S, rel=1e-9)
    status = runtime.status()
    assert status['steps'] == len(steps) and status['skipped_deadlines'] == 0
    assert status['chunks']['accepted'] == 20 and status['segments'] == 1


def test_stamps_follow_the_ros_clock_of_the_first_step_then_simulation_time(
        runtime_factory, chunk_messages, feed):
    runtime, ports, clock = runtime_factory()
    ports.ros_clock_offset_ns = 5_000_000_000         # the node's clock: 5 s ahead
    feed(runtime, chunk_messages(5))
    stamps = np.array(ports.stamps_ns)
    np.testing.assert_array_equal(np.diff(stamps), int(STEP_S * 1e9))
    assert stamps[0] >= ports.ros_clock_offset_ns


def test_simulation_stamps_start_at_the_first_step(runtime_factory, chunk_messages, feed):
    runtime, ports, _ = runtime_factory(stamp_source='simulation')
    ports.ros_clock_offset_ns = 5_000_000_000
    feed(runtime, chunk_messages(3))
    assert ports.stamps_ns[0] == int(STEP_S * 1e9)     # step 1 at 1 ms of simulation time


def test_a_starved_loop_counts_the_wait_and_flags_the_first_step_after_it(
        runtime_factory, chunk_messages, feed):
    runtime, ports, clock = runtime_factory()
    messages = chunk_messages(3)
    feed(runtime, messages[:1])
    # the queue is empty: the next cycle waits for input, which comes from another thread
    feeder = threading.Timer(0.05, runtime.put_chunk, args=messages[1])
    feeder.start()
    runtime.cycle()
    feeder.join()
    feed(runtime, messages[2:])
    status = runtime.status()
    assert status['starvations'] == 1 and not status['waiting_for_input']
    # the step of the first sample after the wait (sample 10: step 11) says so, no other
    starved = decode_records(np.array(ports.records)).starved
    assert [step.step_index for step in ports.steps if step.starved] == [11]
    np.testing.assert_array_equal(np.flatnonzero(starved), [10])


def test_skipped_deadlines_are_counted_and_the_stamps_jump_to_the_clock(
        runtime_factory, chunk_messages, feed):
    runtime, ports, clock = runtime_factory()
    catch_up_s = 1.0  # config/nodes.yaml max_catch_up_s
    messages = chunk_messages(4)
    feed(runtime, messages[:2])
    clock.sleep(3.0)                                    # a 3 s stall of the host
    before = len(ports.steps)
    feed(runtime, messages[2:])
    # the deadlines beyond max_catch_up_s are given up, not caught up
    assert runtime.status()['skipped_deadlines'] >= int((3.0 - catch_up_s) / STEP_S) - 1
    jump_ns = ports.stamps_ns[before] - ports.stamps_ns[before - 1]
    assert jump_ns > 2.0e9                               # re-anchored on the clock
    assert np.all(np.diff(ports.stamps_ns) > 0)          # never back


def test_the_end_of_a_stream_gives_a_step_per_sample(runtime_factory, chunk_messages, feed):
    runtime, ports, _ = runtime_factory(pacing='lockstep')
    feed(runtime, chunk_messages(10, last=True))
    assert len(ports.steps) == 100                       # N samples, N steps
    assert ports.steps[-1].bridged                       # the rail continued past the end


def test_lockstep_and_real_time_give_the_same_records(runtime_factory, chunk_messages, feed):
    messages = chunk_messages(50)
    runs = []
    for pacing in ('realtime', 'lockstep'):
        runtime, ports, _ = runtime_factory(pacing=pacing, stamp_source='simulation')
        runtime.run_id = 7
        feed(runtime, messages)
        runs.append(np.array(ports.records))
    realtime, lockstep = runs
    steps = min(len(realtime), len(lockstep))
    assert steps >= 400
    # to 1e-9 of each field's peak, or of 1 of its unit (m/s², N; the two paths sum in
    # another order)
    scale = np.maximum(np.abs(realtime[:steps]).max(axis=0), 1.0)
    np.testing.assert_allclose(lockstep[:steps] / scale, realtime[:steps] / scale, rtol=0,
                               atol=1e-9)


def test_without_a_per_step_reader_a_wake_takes_a_tick_of_steps_and_the_same_records(
        runtime_factory, chunk_messages, feed):
    tick = node_defaults(SIMULATOR_NODE)['tick_steps']
    assert tick > 1
    messages = chunk_messages(4, chunk_samples=5 * tick)
    runs = []
    for readers in (True, False):
        runtime, ports, clock = runtime_factory(stamp_source='simulation')
        ports.per_step_readers = readers
        runtime.run_id = 7
        start_s = clock()
        feed(runtime, messages)
        runs.append((np.array(ports.records), ports.stamps_ns, np.vstack(ports.batches),
                     len(runtime.schedule.counters.lateness_s), clock() - start_s))
    (per_step, stamps, batches, wakes, took_s), (ticked, tick_stamps, tick_batches,
                                                 tick_wakes, tick_took_s) = runs
    assert len(ticked) == len(per_step) >= 400
    samples = 4 * 5 * tick
    assert wakes == samples and tick_wakes == samples / tick   # a wake per sample's step
    assert tick_took_s == pytest.approx(took_s, rel=1e-9)   # still locked to the clock
    assert tick_stamps == stamps
    # the batch path of the model: to 1e-9 of each field's peak (or of 1 m/s², 1 N)
    scale = np.maximum(np.abs(per_step).max(axis=0), 1.0)
    np.testing.assert_allclose(ticked / scale, per_step / scale, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(tick_batches, ticked[:len(tick_batches)])


def test_a_tick_stamps_its_newest_step_with_the_clock_it_is_taken_at(
        runtime_factory, chunk_messages, feed):
    # the steps of a tick are taken at the deadline of its last: the newest is stamped with
    # the node's clock then, the others 1 ms apart before it (not the first one now and the
    # rest up to a tick in the future)
    tick = node_defaults(SIMULATOR_NODE)['tick_steps']
    runtime, ports, clock = runtime_factory()
    ports.per_step_readers = False
    ports.ros_clock_offset_ns = 5_000_000_000
    runtime.put_chunk(*chunk_messages(1, chunk_samples=3 * tick)[0])
    runtime.wait_to_start()
    runtime.cycle()
    # the tick's samples give their steps but the reconstruction's look-ahead (7): the newest
    # is stamped at the wake, as a wake per step stamps its one step
    assert len(ports.steps) == tick - 7
    assert ports.stamps_ns[-1] == ports.ros_now_ns()
    np.testing.assert_array_equal(np.diff(ports.stamps_ns), int(STEP_S * 1e9))


@pytest.mark.parametrize('pacing', ['realtime', 'lockstep'])
def test_a_loop_waiting_for_input_says_so_every_take_timeout(runtime_factory, chunk_messages,
                                                             feed, pacing):
    # what repeats /clock in the node: called after each 0.1 s take that found no step
    runtime, ports, _ = runtime_factory(pacing=pacing)
    messages = chunk_messages(3)
    feed(runtime, messages[:2])
    assert ports.waits == 0
    feeder = threading.Timer(0.35, runtime.put_chunk, args=messages[2])
    feeder.start()
    runtime.cycle()
    feeder.join()
    if pacing == 'lockstep':   # a cycle is one take: no step, one wait
        assert ports.waits == 1
    else:                      # waits until the input is back (0.35 s: 3 takes of 0.1 s)
        assert 2 <= ports.waits <= 4 and runtime.status()['starvations'] == 1


def test_records_go_out_in_batches_and_a_partial_one_before_a_wait(
        runtime_factory, chunk_messages, feed):
    runtime, ports, _ = runtime_factory(pacing='lockstep', batch_steps=30)
    feed(runtime, chunk_messages(10))
    assert [len(batch) for batch in ports.batches[:3]] == [30, 30, 30]
    runtime._flush_batch_before_waiting()   # what the loop does before it waits for input
    assert sum(len(batch) for batch in ports.batches) == len(ports.records)
    np.testing.assert_array_equal(np.vstack(ports.batches), np.array(ports.records))


@pytest.mark.parametrize('pacing', ['realtime', 'lockstep'])
def test_a_live_stiffness_change_applies_between_steps_over_its_ramp(
        runtime_factory, chunk_messages, feed, pacing):
    # lock-step takes the steps queued in batches: each record still has its own step's Ks3
    runtime, ports, _ = runtime_factory(stiffness_ramp_s=0.05, pacing=pacing)
    before = runtime.simulator.params.elastic_layer_stiffness_n_per_m
    messages = chunk_messages(30)
    feed(runtime, messages[:5])
    changed_at = len(ports.records)
    # 0.04 decade: the 50 ms asked for is more than the stated pace needs (41 ms)
    runtime.change_elastic_layer(stiffness_n_per_m=1.1 * before)
    if pacing == 'realtime':
        feed(runtime, messages[5:])
    else:  # all queued first: batches of up to lockstep_batch_steps across the ramp
        for message in messages[5:]:
            runtime.put_chunk(*message)
        while not runtime.inputs.short_of_a_step():
            runtime.cycle()
    stiffness = np.array(ports.records)[:, STEP_FIELDS.index('elastic_layer_stiffness_n_per_m')]
    assert np.all(stiffness[:changed_at] == before)
    assert np.all(np.diff(stiffness) >= 0) and stiffness[-1] == 1.1 * before
    ramping = (stiffness > before) & (stiffness < 1.1 * before)
    assert 0.05 / STEP_S - 2 <= np.count_nonzero(ramping) <= 0.05 / STEP_S  # the 50 ms ramp
    assert np.all(np.diff(stiffness[ramping]) > 0)          # a new Ks3 every step of it
    assert runtime.status()['stiffness_changes'] == 1


def test_a_live_change_outside_the_presets_range_is_refused_and_changes_nothing(
        runtime_factory, chunk_messages, feed):
    runtime, ports, _ = runtime_factory()
    before = runtime.simulator.params
    for change in ({'stiffness_n_per_m': 1.0e2}, {'stiffness_n_per_m': 1.0e12},
                   {'damping_n_s_per_m': 2.0e7},
                   {'stiffness_n_per_m': 2.0e8, 'damping_n_s_per_m': -1.0}):
        with pytest.raises(ParameterRangeError, match="outside the preset's range"):
            runtime.change_elastic_layer(**change)
    feed(runtime, chunk_messages(20))
    records = np.array(ports.records)
    assert np.all(records[:, STEP_FIELDS.index('elastic_layer_stiffness_n_per_m')]
                  == before.elastic_layer_stiffness_n_per_m)
    assert runtime.target == before and runtime.status()['stiffness_changes'] == 0


def test_a_change_across_decades_takes_the_stated_time_per_decade(
        runtime_factory, chunk_messages, feed):
    # 1e8 -> 1e10 N/m asked for at once: two decades, ramped over 2 x the settings' pace
    runtime, ports, _ = runtime_factory(stiffness_ramp_s=0.0)
    per_decade_s = runtime.simulator.settings.elastic_layer_ramp_s_per_decade
    assert per_decade_s > 0
    feed(runtime, chunk_messages(5))
    ramp_s = runtime.change_elastic_layer(stiffness_n_per_m=1.0e10)
    assert ramp_s == pytest.approx(2.0 * per_decade_s)
    feed(runtime, chunk_messages(int(ramp_s / STEP_S / 10) + 20)[5:])
    stiffness = np.array(ports.records)[:, STEP_FIELDS.index('elastic_layer_stiffness_n_per_m')]
    ramping = (stiffness > 1.0e8) & (stiffness < 1.0e10)
    assert np.count_nonzero(ramping) == pytest.approx(ramp_s / STEP_S, abs=2)
    assert np.all(np.diff(stiffness) >= 0) and stiffness[-1] == 1.0e10


def test_lockstep_holds_while_a_recorder_is_a_window_behind(runtime_factory, chunk_messages):
    book = ProgressBook()
    waits: list[float] = []
    values_topic = '/railvib/vehicle/step'
    runtime, ports, clock = runtime_factory(
        {'record_topic': values_topic, 'progress': book, 'wait_for_progress': waits.append},
        pacing='lockstep')
    runtime.counters.steps = OUTPUT_WINDOW_STEPS + 10
    book.add(recorder_report('/bag_recorder', {values_topic: (runtime.run_id, 5)}), clock())
    assert runtime.recorders_behind(clock()) == OUTPUT_WINDOW_STEPS + 5
    runtime.stop.set()
    runtime._wait_for_recorders()                       # returns: stopping
    runtime.stop.clear()
    book.add(recorder_report('/bag_recorder', {values_topic: (runtime.run_id, 10)}), clock())
    runtime._wait_for_recorders()                       # within the window: no wait
    assert waits == []
    # another run's report (a restarted simulator's records) does not hold this one
    book.add(recorder_report('/bag_recorder', {values_topic: (runtime.run_id + 1, 0)}),
             clock())
    assert runtime.recorders_behind(clock()) == 0


def test_build_runtime_refuses_a_stream_rate_the_model_does_not_integrate():
    from railvib_ros.errors import ConfigError
    from railvib_ros.nodes.parameters import node_defaults

    values = {**node_defaults('vehicle_simulator'), 'input_samples_per_step': 3}
    _, params, settings = load_model(values)
    with pytest.raises(ConfigError, match='input_samples_per_step: must be 1 or equal'):
        build_runtime(values, params, settings, ports=None)


def test_run_returns_when_closed_before_any_input(runtime_factory):
    runtime, _, _ = runtime_factory()
    thread = threading.Thread(target=runtime.run)
    thread.start()
    time.sleep(0.05)
    runtime.close()
    thread.join(timeout=5.0)
    assert not thread.is_alive()


def test_an_impact_the_input_cannot_carry_is_flagged_counted_and_warned(
        runtime_factory, chunk_messages, feed):
    # a fresh 50 mm flat (0.69 mm deep) at 20 m/s on the 1 kHz stream: a 2.5 ms impact the
    # samples cannot carry (follower.py); the smooth rail alone is never flagged
    flagged = {}
    for flats in ([], ['axle1_left length_m=0.05 start_m=1.0']):
        runtime, ports, _ = runtime_factory(wheel_flats=flats)
        feed(runtime, chunk_messages(60))
        records = decode_records(np.array(ports.records))
        flagged[bool(flats)] = records.under_sampled
        assert runtime.status()['under_sampled_steps'] == int(records.under_sampled.sum())
        assert [step.under_sampled for step in ports.steps] == records.under_sampled.tolist()
        remedy = [w for w in ports.warnings if 'under_sampled' in w]
        assert bool(remedy) == bool(flats), ports.warnings
    assert not flagged[False].any()
    # from the reconstruction's look-ahead before the first turn's impact (1.0 m: step 50)
    # to the end of the run (the flat strikes every 2πR = 2.8 m, each hit held 0.25 s)
    first = int(np.flatnonzero(flagged[True])[0])
    assert 40 <= first <= 50 and flagged[True][first:].all()
