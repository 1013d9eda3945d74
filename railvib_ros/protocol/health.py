"""A node's health from its counters: the level and message of its ``/diagnostics`` status.

No ROS import: :mod:`railvib_ros.nodes.diagnostics` puts the result in a
``diagnostic_msgs/DiagnosticStatus`` (levels as there: OK 0, WARN 1, ERROR 2). A counter that
grew since the last report raises the level of this one; what made it is the message, every
counter is a key-value. What is an error: data lost or refused (dropped samples, skipped
steps, chunks dropped as malformed or non-finite or at another rate, another simulator on the
same topics); what is a warning: waiting for input (starvation), a stream handled (gap,
restart, resync, stale or implausible chunk), a refused parameter change, a live change's
transient, steps flagged under-sampled (an impact the input rate cannot carry). A real-time
loop more than 1 ms late that caught up (an overrun: several a second on a loaded 2-core host)
changes no output (the stamps are simulation time): it is said, not warned about; a loop too
late to catch up skips steps, an error.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

__all__ = ['generator_health', 'Health', 'OK', 'recorder_health', 'WARN', 'ERROR',
           'simulator_health']

WAIT_WARN_S = 2.0
"""A generator still waiting for its consumers after this (s) warns."""

OK, WARN, ERROR = 0, 1, 2

_SIMULATOR_COUNTERS = (
    # (status key, level when it grows, what it means)
    ('dropped_samples', ERROR, 'input samples dropped'),
    # model time fell behind the wall clock: stamps jump, no step is lost
    ('skipped_deadlines', WARN, 'deadlines given up (too late to catch up; no step lost)'),
    ('overruns', OK, 'times 1 ms late, caught up'),
    ('starvations', WARN, 'waited for track input'),
    ('refused_parameters', WARN, 'parameter changes refused'),
    ('change_transients', WARN, 'live change with a transient'),
    ('refused_publishes', WARN, 'publishes refused by the middleware'),
    ('under_sampled_steps', WARN, 'steps under-sampled: an impact the input rate cannot carry '
     '(more input samples a step: docs/defects.md)'),
)
_CHUNK_LEVELS = {'malformed': ERROR, 'non_finite': ERROR, 'rate_mismatch': ERROR,
                 'implausible_rail': ERROR, 'overflow': ERROR,
                 'gap': WARN, 'restart': WARN, 'resync': WARN, 'implausible': WARN,
                 'stale': WARN}


@dataclass(frozen=True)
class Health:
    """One report: level, one-line message, and the counters as text key-values."""

    level: int
    message: str
    values: dict[str, str]


def simulator_health(status: Mapping, previous: Mapping | None) -> Health:
    """The simulator's health from its status (``VehicleSimulatorNode.status()``) and the
    status of the previous report (``None``: the first)."""
    before = previous or {}
    level, reasons = OK, []
    for key, key_level, meaning in _SIMULATOR_COUNTERS:
        grown = status.get(key, 0) - before.get(key, 0)
        if grown > 0:
            level = max(level, key_level)
            reasons.append(f'{grown} {meaning}')
    chunks, chunks_before = status.get('chunks', {}), before.get('chunks', {})
    for verdict, verdict_level in _CHUNK_LEVELS.items():
        grown = chunks.get(verdict, 0) - chunks_before.get(verdict, 0)
        if grown > 0:
            level = max(level, verdict_level)
            reasons.append(f'{grown} {verdict} chunk(s)')
    if status.get('other_simulators', 0):
        level = ERROR
        reasons.append(f'{status["other_simulators"]} other simulator(s) on the step topic')
    if status.get('other_generators', 0):
        level = ERROR
        reasons.append(f'{status["other_generators"]} other generator(s) on the stream (the '
                       'newest stream is followed)')
    if status.get('waiting_for_input'):
        reasons.append('waiting for track input')
    elif not status.get('steps'):
        reasons.append('no step yet: waiting for the stream')
    values = {key: str(value) for key, value in status.items() if key != 'chunks'}
    values.update({f'chunks_{verdict}': str(count) for verdict, count in chunks.items()})
    if status.get('steps') and not status.get('waiting_for_input'):
        reasons.insert(0, 'stepping')
    return Health(level, '; '.join(reasons), values)


def generator_health(*, missing: list[str], waited_s: float, samples: int,
                     ended: bool, refused_publishes: int = 0) -> Health:
    """The generator's health: waiting for ``missing`` (links of its handshake) for
    ``waited_s``, ``samples`` streamed, the stream ``ended`` (``duration_s`` reached),
    ``refused_publishes`` chunks the middleware refused to publish (a WARN: lost chunks)."""
    values = {'samples': str(samples), 'waiting_for': '; '.join(missing),
              'refused_publishes': str(refused_publishes)}
    if refused_publishes:
        return Health(WARN, f'{refused_publishes} chunk(s) refused by the middleware', values)
    if missing:
        return Health(WARN if waited_s > WAIT_WARN_S else OK,
                      f'waiting for: {"; ".join(missing)}', values)
    return Health(OK, f'stream ended after {samples} samples' if ended else
                  f'streaming: {samples} samples', values)


def recorder_health(counts: Mapping[str, int], unclocked: int,
                    previous_unclocked: int) -> Health:
    """The recorder's health from its message counts per topic and the messages stamped 0
    (``use_sim_time`` without ``/clock``) now and at the previous report."""
    values = {topic: str(count) for topic, count in counts.items()}
    values['stamped_0'] = str(unclocked)
    message = f'recording: {sum(counts.values())} messages'
    if unclocked > previous_unclocked:
        return Health(WARN, f'{message}; {unclocked - previous_unclocked} stamped 0 '
                      '(use_sim_time, no /clock)', values)
    return Health(OK, message, values)
