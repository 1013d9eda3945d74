"""Health levels of the simulator's /diagnostics status from its counters."""
from __future__ import annotations

from railvib_ros.protocol.health import (
    ERROR, generator_health, OK, recorder_health, simulator_health, WARN, WAIT_WARN_S)

QUIET = {'steps': 1000, 'overruns': 0, 'skipped_deadlines': 0, 'dropped_samples': 0,
         'starvations': 0, 'refused_parameters': 0, 'change_transients': 0,
         'other_simulators': 0, 'waiting_for_input': False,
         'chunks': {'accepted': 100, 'gap': 0, 'malformed': 0}}


def _grown(**changes):
    status = {**QUIET, **{k: v for k, v in changes.items() if k != 'chunks'}}
    status['chunks'] = {**QUIET['chunks'], **changes.get('chunks', {})}
    return status


def test_a_quiet_run_is_ok_and_every_counter_is_a_value():
    health = simulator_health(QUIET, None)
    assert health.level == OK and health.message == 'stepping'  # steps > 0
    assert health.values['steps'] == '1000' and health.values['chunks_accepted'] == '100'


def test_counters_that_grew_since_the_last_report_set_the_level():
    assert simulator_health(_grown(starvations=2), QUIET).level == WARN
    late = simulator_health(_grown(overruns=2), QUIET)  # caught up: no output changed
    assert late.level == OK and late.message == 'stepping; 2 times 1 ms late, caught up'
    assert simulator_health(_grown(skipped_deadlines=5), QUIET).level == WARN  # no step lost
    assert simulator_health(_grown(refused_parameters=1), QUIET).message == (
        'stepping; 1 parameter changes refused')
    assert simulator_health(_grown(chunks={'gap': 1}), QUIET).level == WARN
    lost = simulator_health(_grown(dropped_samples=10, chunks={'malformed': 1}), QUIET)
    assert lost.level == ERROR
    assert lost.message == 'stepping; 10 input samples dropped; 1 malformed chunk(s)'


def test_under_sampled_steps_warn_with_the_remedy():
    before = {**QUIET, 'under_sampled_steps': 0}
    health = simulator_health(_grown(under_sampled_steps=250), before)
    assert health.level == WARN
    assert '250 steps under-sampled' in health.message
    assert 'more input samples a step' in health.message


def test_before_the_first_step_it_says_so():
    assert simulator_health({**QUIET, 'steps': 0}, None).message == (
        'no step yet: waiting for the stream')


def test_a_counter_that_did_not_grow_since_is_ok_again():
    earlier = _grown(starvations=2)
    assert simulator_health(earlier, earlier).level == OK


def test_another_simulator_is_an_error_while_it_is_there():
    assert simulator_health(_grown(other_simulators=1), _grown(other_simulators=1)).level == (
        ERROR)


def test_another_generator_is_an_error_while_it_is_there():
    health = simulator_health(_grown(other_generators=1), _grown(other_generators=1))
    assert health.level == ERROR and '1 other generator(s) on the stream' in health.message


def test_a_rail_beyond_its_bounds_and_a_full_queue_are_errors():
    assert simulator_health(_grown(chunks={'implausible_rail': 1}), QUIET).level == ERROR
    assert simulator_health(_grown(chunks={'overflow': 1}), QUIET).level == ERROR


def test_publishes_the_middleware_refused_warn():
    # a reader killed with -9 can make a reliable writer fail for a while (seen under load)
    assert simulator_health(_grown(refused_publishes=3), QUIET).message == (
        'stepping; 3 publishes refused by the middleware')
    assert simulator_health(_grown(refused_publishes=3), QUIET).level == WARN
    refused = generator_health(missing=[], waited_s=9, samples=500, ended=False,
                               refused_publishes=2)
    assert refused.level == WARN and refused.values['refused_publishes'] == '2'


def test_a_generator_waiting_long_for_its_consumers_warns():
    waiting = {'missing': ['/bag_recorder: no ready report (not started?)'], 'samples': 0,
               'ended': False}
    assert generator_health(waited_s=0.5, **waiting).level == OK  # discovery takes a moment
    late = generator_health(waited_s=WAIT_WARN_S + 1, **waiting)
    assert late.level == WARN and late.message.startswith('waiting for: /bag_recorder')
    assert generator_health(missing=[], waited_s=9, samples=500, ended=False).message == (
        'streaming: 500 samples')
    assert generator_health(missing=[], waited_s=9, samples=500, ended=True).level == OK


def test_a_recorder_stamping_0_warns():
    counts = {'/railvib/vehicle/step': 10}
    assert recorder_health(counts, 0, 0).message == 'recording: 10 messages'
    assert recorder_health(counts, 5, 2).level == WARN
    assert recorder_health(counts, 5, 5).level == OK
