"""The vehicle simulator's runtime: all it does between a message in and a record out, no ROS.

:class:`SimulatorRuntime` is what the ``vehicle_simulator`` node runs: the input path
(:class:`~railvib_ros.runtime.input_queue.InputQueue`), the model on the track
(:class:`~railvib_ros.model.follower.TrackFollower`), live elastic-layer changes (compiled on
the caller's thread, applied between steps), the stepping decisions and the records. The node
adapts it to ROS through :class:`SimulatorPorts` (publishers, graph queries, its logger, its
ROS clock); the clock and the sleep of the pacing are injected, so all of it runs in a test
without DDS.

Stepping (:meth:`SimulatorRuntime.run`): model time starts with the stream — wait for its
first sample, then until the peers of ``wait_for_nodes`` are matched both ways (samples queue
up meanwhile), then at most ``match_timeout_s`` for any other discovered subscriber. Pacing:

- ``realtime``: model time locked to the wall clock (:class:`~railvib_ros.runtime.pacing.\
RealTimeSchedule`); without input the model waits (a starvation, counted) and the schedule
  restarts when input is back: no step on invented rail. While no per-step output has a
  subscriber (the records go out in batches) the loop wakes once per ``tick_steps`` steps
  (at most ``batch_steps``) and takes them at once (the model's batch path, several times
  cheaper per step); with one, once per step;
- ``lockstep``: one step per input sample, up to ``lockstep_batch_steps`` at a time, held
  while a recorder of the records is more than OUTPUT_WINDOW_STEPS behind
  (:mod:`railvib_ros.protocol.flow`).

Stamps (``stamps_on_ros_clock``): the ROS clock at the schedule's start plus simulation time,
so 1 ms apart; after a wait or skip that left them more than ``max_catch_up_s`` behind that
clock they jump to it, never back. Otherwise simulation time from 0.
"""
from __future__ import annotations

import queue
import random
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np

from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.model.wheels import WHEEL_NAMES
from railvib_ros.model.follower import FollowedStep, TrackFollower
from railvib_ros.model.parameters import SimulationSettings, VehicleParameters
from railvib_ros.model.presets import load_vehicle_config, VehicleConfig
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.protocol.flow import OUTPUT_WINDOW_STEPS, ProgressBook
from railvib_ros.protocol.graph import SIMULATOR_NODE
from railvib_ros.protocol.step_record import encode_record, FIELD_COUNT
from railvib_ros.protocol.stream import CheckedChunk, StreamMonitor
from railvib_ros.runtime.input_queue import InputQueue, QueuedSample
from railvib_ros.runtime.pacing import RealTimeSchedule
from railvib_ros.runtime.transient import TransientWatch
from railvib_ros.track.plausibility import load_rail_bounds
from railvib_ros.model.wheel_flats import wheel_flat_from_text

__all__ = ['build_runtime', 'load_model', 'PacingSettings', 'SimulatorCounters', 'SimulatorPorts',
           'SimulatorRuntime', 'WAIT_REPORT_S', 'wake_steps']

WAIT_REPORT_S = 2.0
"""Waiting longer than this (s) for the nodes of ``wait_for_nodes`` is logged (every 5 s)."""


@dataclass(frozen=True, kw_only=True)
class PacingSettings:
    """How the runtime steps (the node's parameters of the same names)."""

    lockstep: bool
    max_catch_up_s: float
    max_catch_up_rate: float
    batch_steps: int             # records per batch on the step-batch topic (0: none)
    stamps_on_ros_clock: bool
    match_timeout_s: float       # longest wait for discovered subscribers before step 1
    lockstep_batch_steps: int    # lock-step maps up to this many steps' samples at once
    tick_steps: int              # real time: steps per wake while no per-step subscriber

    @property
    def wake_steps(self) -> int:
        """Real time, no per-step subscriber: steps per wake (:func:`wake_steps`)."""
        return wake_steps(self.tick_steps, self.batch_steps)


def wake_steps(tick_steps: int, batch_steps: int) -> int:
    """Steps a real-time wake takes while no per-step output has a subscriber: ``tick_steps``
    but no more than a batch (so the batches still go out ``batch_steps`` apart)."""
    return min(tick_steps, batch_steps or tick_steps)


def under_sampled_warning(samples_per_step: int, step_s: float) -> str:
    """What the node says when steps are flagged ``under_sampled``, with the remedy for its
    input rate (``samples_per_step`` a step of ``step_s``)."""
    remedy = ('stream it at the sub-step rate: impacts:=true, or the generator\'s '
              'sample_rate_hz 10x and the simulator\'s scheme hertz, substeps = '
              'input_samples_per_step = 10' if samples_per_step == 1 else
              'its kinks need more samples a step (impact_substeps), or railvib defect-check '
              'offline')
    return (f'steps flagged under_sampled: an impact (a dip, a joint, a flat) the '
            f'{samples_per_step / step_s:g} Hz input cannot carry, contact forces may be off '
            f'by more than 2 % of P0; {remedy} (docs/defects.md, "Impacts in the live graph")')


@dataclass
class SimulatorCounters:
    """What the stepping loop counts (reported on the status topic and at exit)."""

    steps: int = 0
    starvations: int = 0
    starved_s: float = 0.0
    waiting_since_s: float | None = None   # clock of the runtime
    stiffness_changes: int = 0
    change_transients: int = 0
    under_sampled_steps: int = 0


class SimulatorPorts(Protocol):
    """What the runtime needs of its node."""

    def missing_peers(self) -> list[str]:
        """The nodes of ``wait_for_nodes`` not yet matched both ways (text per node)."""

    def outputs_matched(self) -> bool:
        """Every subscription the graph knows of is matched to the outputs."""

    def per_step_subscribed(self) -> bool:
        """An output published per step (not in batches) has a subscriber."""

    def publish_step(self, step: FollowedStep, record: np.ndarray, stamp_ns: int) -> None:
        """Publish one step: its record and its stamped outputs."""

    def publish_batch(self, records: np.ndarray) -> None:
        """Publish ``(n, FIELD_COUNT)`` records on the step-batch topic."""

    def waiting(self) -> None:
        """The loop waits for input (called every 0.1 s of it): /clock repeats its last time
        (best effort may have lost it, and a node on sim time would stay behind)."""

    def ros_now_ns(self) -> int:
        """The node's ROS clock (ns)."""

    def warn(self, message: str, *, key: str | None = None, period_s: float = 1.0) -> None:
        """Log a warning; with a ``key``, at most once per ``period_s`` per key."""


class SimulatorRuntime:
    """The simulator node's runtime (see the module docstring).

    Args:
        follower: the model on the track.
        inputs: the checked input queue.
        pacing: how to step.
        ports: the node's side.
        record_topic, typed_topics: resolved names of the record and per-wheel outputs (the
            recorders' progress reports name them).
        progress: the recorders' progress (lock-step back-pressure), with ``wait_for_progress``
            sleeping until the next report.
        clock_s, sleep: a monotonic clock (s) and a sleep (s).
    """

    def __init__(self, *, follower: TrackFollower, inputs: InputQueue, pacing: PacingSettings,
                 ports: SimulatorPorts, record_topic: str = '',
                 typed_topics: Sequence[str] = (), progress: ProgressBook | None = None,
                 wait_for_progress: Callable[[float], None] = time.sleep,
                 clock_s: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.follower = follower
        self.simulator = follower.simulator
        self.inputs = inputs
        self.pacing = pacing
        self.counters = SimulatorCounters()
        self._ports = ports
        self._clock_s = clock_s
        self._step_s = self.simulator.settings.output_step_s
        self._step_ns = int(round(self._step_s * 1e9))
        self.schedule = RealTimeSchedule(
            step_s=self._step_s, max_catch_up_s=pacing.max_catch_up_s,
            max_catch_up_rate=pacing.max_catch_up_rate, now=clock_s, sleep=sleep)
        self._transients = TransientWatch(step_s=self._step_s)
        self._under_sampled_warning = under_sampled_warning(
            self.simulator.input_samples_per_step, self._step_s)
        # compiled changes, from the parameter thread to the stepping thread, in order
        self._plans: queue.SimpleQueue = queue.SimpleQueue()
        self._target_params = self.simulator.params  # what the last accepted change asked for
        self.ramp_s = 0.0
        # tells this run's records from a restarted or a second simulator's (exact in a double)
        self.run_id = random.getrandbits(52)
        self._record_topic = record_topic
        self._typed_topics = tuple(typed_topics)
        self._progress = progress if progress is not None else ProgressBook()  # none: no hold
        self._wait_for_progress = wait_for_progress
        self._record = np.empty(FIELD_COUNT)
        self._batch = np.empty((max(pacing.batch_steps, 1), FIELD_COUNT))
        self._batched = 0
        # stamp = step index x step + offset; the offset is set when the schedule (re)starts
        self._stamp_offset_ns = 0
        self._anchor_stamps = pacing.stamps_on_ros_clock
        self._restamp_after_ns = int(pacing.max_catch_up_s * 1e9)
        self.first_stamp_ns: int | None = None
        self.started = False   # wait_to_start has returned: the schedule runs
        self.stop = threading.Event()

    # -- the parameter thread ------------------------------------------------------------

    @property
    def target(self) -> VehicleParameters:
        """The parameters the last accepted live change asked for (a ramp may be on its way)."""
        return self._target_params

    def change_elastic_layer(self, *, stiffness_n_per_m: float | None = None,
                             damping_n_s_per_m: float | None = None) -> float:
        """Plan a live change (compiled here) for the stepper to apply; return its ramp (s).

        The ramp is :attr:`ramp_s`, or longer for a large change of Ks3: at least the
        settings' ``elastic_layer_ramp_s_per_decade`` per decade between the last change's
        target and this one (a faster ramp across decades rings the hub modes:
        config/vehicle.yaml).

        Raises:
            ParameterRangeError: a value outside the preset's ``elastic_layer_range`` (or one
                the model cannot take); nothing is changed.
        """
        layer_range = self._target_params.elastic_layer_range
        problem = layer_range and layer_range.problem(stiffness_n_per_m, damping_n_s_per_m)
        if problem:
            raise ParameterRangeError(problem)
        before = self._target_params
        target = before.with_elastic_layer(stiffness_n_per_m=stiffness_n_per_m,
                                           damping_n_s_per_m=damping_n_s_per_m)
        decades = abs(np.log10(target.elastic_layer_stiffness_n_per_m
                               / before.elastic_layer_stiffness_n_per_m))
        ramp_s = max(self.ramp_s,
                     decades * self.simulator.settings.elastic_layer_ramp_s_per_decade)
        plan = self.simulator.plan_elastic_layer(
            stiffness_n_per_m=target.elastic_layer_stiffness_n_per_m,
            damping_n_s_per_m=target.elastic_layer_damping_n_s_per_m, ramp_s=ramp_s)
        self._target_params = target
        self._plans.put((plan, ramp_s))
        return ramp_s

    def put_chunk(self, labels: list[str], sizes: list[int], data: np.ndarray) -> CheckedChunk:
        """One irregularity message (the subscription's thread)."""
        return self.inputs.put_chunk(labels, sizes, data)

    def close(self) -> None:
        """Make :meth:`run` return (from any thread)."""
        self.stop.set()
        self.inputs.close()

    # -- the stepping thread -------------------------------------------------------------

    def run(self) -> None:
        """Wait for the start (see the module docstring), then step until :meth:`close`."""
        if not self.wait_to_start():
            return
        while not self.stop.is_set():
            self.cycle()

    def wait_to_start(self) -> bool:
        """Wait for input and the peers; False if closed meanwhile."""
        stop = self.stop
        while not self.inputs.wait_for_input(0.1) and not stop.is_set():
            pass
        began_s = self._clock_s()
        while (missing := self._ports.missing_peers()) and not stop.wait(0.01):
            if self._clock_s() - began_s > WAIT_REPORT_S:
                self._ports.warn(f'waiting for: {"; ".join(missing)}', key='peers',
                                 period_s=5.0)
        settle_until_s = self._clock_s() + self.pacing.match_timeout_s
        while not self._ports.outputs_matched() and self._clock_s() < settle_until_s:
            stop.wait(0.01)
        self.schedule.restart()
        self.started = not stop.is_set()
        return self.started

    def cycle(self) -> None:
        """Take the next step(s): wait for their input and time, step, publish."""
        inputs = self.inputs
        if self.pacing.lockstep:
            self._wait_for_recorders()
            self._flush_batch_before_waiting()
            steps_samples = inputs.take(wait=True, max_steps=self.pacing.lockstep_batch_steps)
            if steps_samples is None:
                self._ports.waiting()
            starved = False
        else:
            tick = 1 if self._ports.per_step_subscribed() else self.pacing.wake_steps
            if self.schedule.wait_for_next(tick):  # deadlines skipped: the stamps may jump
                self._anchor_stamps = self.pacing.stamps_on_ros_clock
            steps_samples = inputs.take(wait=False, max_steps=tick)
            starved = steps_samples is None
            if steps_samples is None:
                steps_samples = self._wait_for_input()
                self.schedule.stepped()
            else:  # a short take (a segment's end, input running out) is due again at once
                self.schedule.stepped(short_steps=tick - len(steps_samples))
        if steps_samples is not None:
            self.step(steps_samples, starved=starved)

    def _wait_for_input(self) -> list[list[QueuedSample]] | None:
        # starved: model time waits for the track, then the real-time schedule restarts from
        # the moment input is back
        counters = self.counters
        counters.waiting_since_s = self._clock_s()
        self._flush_batch_before_waiting()
        steps_samples = None
        while steps_samples is None and not self.stop.is_set():
            steps_samples = self.inputs.take(wait=True)
            if steps_samples is None:
                self._ports.waiting()
        if steps_samples is not None:
            counters.starvations += 1
            counters.starved_s += self._clock_s() - counters.waiting_since_s
        counters.waiting_since_s = None
        self.schedule.restart()
        self._anchor_stamps = self.pacing.stamps_on_ros_clock
        return steps_samples

    def step(self, steps_samples: list[list[QueuedSample]], *, starved: bool = False) -> None:
        """Step the model on whole steps' samples (a new segment only first) and publish."""
        while not self._plans.empty():
            plan, ramp_s = self._plans.get()
            self.simulator.apply(plan)
            self._transients.change(ramp_s)
            self.counters.stiffness_changes += 1
        if self.simulator.ramping and len(steps_samples) > 1:
            # the record carries the Ks3/Cs3 of its own step: while a ramp moves them every
            # step, the steps go one at a time
            for index, samples in enumerate(steps_samples):
                self.step([samples], starved=starved and index == 0)
            return
        steps = self.follower.push_steps(
            steps_samples, new_segment=steps_samples[0][0].begins_segment, starved=starved)
        if steps_samples[-1][-1].ends_stream:  # the last steps on the rail continued past it
            steps += self.follower.finish_segment()
        if steps and self._anchor_stamps:
            self._anchor_stamps_at(steps[-1].step_index)
        for step in steps:
            self.counters.steps += 1
            self._publish(step)

    def _publish(self, step: FollowedStep) -> None:
        params = self.simulator.params
        record = self._record
        encode_record(step.result, step_index=step.step_index,
                      stiffness_n_per_m=params.elastic_layer_stiffness_n_per_m,
                      damping_n_s_per_m=params.elastic_layer_damping_n_s_per_m,
                      starved=step.starved, out=record, segment=step.segment,
                      bridged=step.bridged, under_sampled=step.under_sampled,
                      run_id=self.run_id)
        if step.under_sampled:
            self.counters.under_sampled_steps += 1
            self._ports.warn(self._under_sampled_warning, key='under_sampled', period_s=10.0)
        if self.pacing.batch_steps:
            self._batch[self._batched] = record
            self._batched += 1
            if self._batched == self.pacing.batch_steps:
                self._publish_batch()
        transient = self._transients.observe(step.result.hub_acceleration_m_per_s2)
        if transient is not None:
            self.counters.change_transients += 1
            self._ports.warn(
                f'the live elastic-layer change to Ks3 {params.elastic_layer_stiffness_n_per_m:g} '
                f'N/m gave a transient: peak hub acceleration {transient.peak_m_per_s2:.4g} '
                f'm/s², {transient.ratio:.3g} x the {transient.reference_m_per_s2:.4g} m/s² '
                f'before it; a longer stiffness_ramp_s (now {self.ramp_s:g} s) makes it smaller')
        self._ports.publish_step(step, record, self._stamp_ns(step.step_index))

    def _anchor_stamps_at(self, step_index: int) -> None:
        # the schedule (re)started: stamps that fell behind the node's clock by more than
        # max_catch_up_s (at the first step: by the whole wall time) jump to it, so that the
        # newest step taken now (the last of a tick) is stamped now; a short wait keeps them
        # 1 ms apart. They never go back (0 with use_sim_time before any /clock: simulation
        # time)
        self._anchor_stamps = False
        behind_ns = (self._ports.ros_now_ns() - step_index * self._step_ns
                     - self._stamp_offset_ns)
        if behind_ns > self._restamp_after_ns:
            self._stamp_offset_ns += behind_ns

    def _stamp_ns(self, step_index: int) -> int:
        stamp_ns = self._stamp_offset_ns + step_index * self._step_ns
        if self.first_stamp_ns is None:
            self.first_stamp_ns = stamp_ns
        return stamp_ns

    def _publish_batch(self) -> None:
        """Send the records batched so far (a full batch, or what there is before a wait)."""
        count, self._batched = self._batched, 0
        self._ports.publish_batch(self._batch[:count])

    def _flush_batch_before_waiting(self) -> None:
        # a partial batch goes out before the loop waits for input, not after it
        if self._batched and self.inputs.short_of_a_step():
            self._publish_batch()

    def recorders_behind(self, now_s: float) -> int:
        """Steps the slowest recorder that reports on our records or per-wheel messages is
        behind (0 if none reports)."""
        book = self._progress
        received = book.received(self._record_topic, self.run_id, now_s)
        behind = 0 if received is None else self.counters.steps - received
        if self.first_stamp_ns is not None:
            # a per-wheel message's stamp tells its step (stamps are 1 ms apart in lock-step);
            # stamps before this run's first are another run's
            latest_ns = self._stamp_offset_ns + self.counters.steps * self._step_ns
            for typed in self._typed_topics:
                stamp_ns = book.stamp(typed, self.first_stamp_ns, now_s)
                if stamp_ns is not None:
                    behind = max(behind, (latest_ns - stamp_ns) // self._step_ns)
        return behind

    def _wait_for_recorders(self) -> None:
        # hold the next step while a recorder is more than OUTPUT_WINDOW_STEPS behind (so no
        # queue overflows)
        while not self.stop.is_set() and self.recorders_behind(
                self._clock_s()) > OUTPUT_WINDOW_STEPS:
            self._wait_for_progress(0.01)

    # -- reports -------------------------------------------------------------------------

    def status(self) -> dict:
        """Counters of the loop and of the stream monitor, as a JSON-able dict."""
        counters = self.counters
        schedule = self.schedule.counters
        lateness = np.array(tuple(schedule.lateness_s) or (0.0,))
        monitor = self.inputs.monitor.counters
        return {
            'steps': counters.steps, 'sim_time_s': self.simulator.time_s,
            'starvations': counters.starvations, 'starved_s': counters.starved_s,
            'waiting_for_input': counters.waiting_since_s is not None,
            'overruns': schedule.overruns,
            'skipped_deadlines': schedule.skipped_deadlines,
            'dropped_samples': self.inputs.dropped_samples,
            'stiffness_changes': counters.stiffness_changes,
            'change_transients': counters.change_transients,
            'under_sampled_steps': counters.under_sampled_steps,
            'elastic_layer_stiffness_n_per_m':
                self.simulator.params.elastic_layer_stiffness_n_per_m,
            'lateness_p50_s': float(np.percentile(lateness, 50)),
            'lateness_p99_s': float(np.percentile(lateness, 99)),
            'lateness_max_s': schedule.max_lateness_s,
            'chunks': dict(monitor.chunks),
            'missing_samples': monitor.missing_samples,
            'bridged_samples': monitor.bridged_samples,
            'segments': self.follower.segment + 1,
            'queued_samples': len(self.inputs),
        }


def load_model(values: Mapping[str, Any]) -> tuple[VehicleConfig, VehicleParameters,
                                                   SimulationSettings]:
    """The vehicle config, parameters and settings the simulator's parameters ``values``
    (config/nodes.yaml's names) select."""
    config = load_vehicle_config(values['vehicle_config_file'] or None)
    params = config.preset(values['vehicle_preset'] or None,
                           track_support=values['track_support'] or None)
    settings = config.settings(scheme=values['scheme'], substeps=values['substeps'],
                               contact_model=values['contact_model'],
                               integrator=values['integrator'],
                               rail_reconstruction=values['rail_reconstruction'])
    return config, params, settings


def build_runtime(values: Mapping[str, Any], params: VehicleParameters,
                  settings: SimulationSettings, **ports: Any) -> SimulatorRuntime:
    """The runtime of the simulator's parameters ``values`` on ``params`` and ``settings``
    (``ports``: the rest of :class:`SimulatorRuntime`'s arguments).

    Raises:
        ConfigError: a parameter that does not fit the model, in one line.
    """
    per_step = values['input_samples_per_step']
    if per_step not in (1, settings.substeps):
        raise ConfigError(f'{SIMULATOR_NODE}: parameter input_samples_per_step: must be 1 or '
                          f'equal to substeps ({settings.substeps}), got {per_step}')
    try:
        flats = [wheel_flat_from_text(text, wheel_radius_m=params.wheel_radius_m,
                                      wheel_names=WHEEL_NAMES)
                 for text in values['wheel_flats']]
    except ParameterRangeError as exc:
        raise ConfigError(f'{SIMULATOR_NODE}: parameter wheel_flats: {exc}') from None
    simulator = VehicleSimulator(params=params, settings=settings,
                                 input_samples_per_step=per_step)
    follower = TrackFollower(simulator, trailing_distances_m(params), wheel_flats=flats)
    lockstep = values['pacing'] == 'lockstep'
    # the stream must come at the rate the model integrates its samples at
    rate_hz = per_step / settings.output_step_s
    inputs = InputQueue(
        StreamMonitor(rate_hz=rate_hz, max_bridge_samples=int(round(
            values['max_bridge_s'] * rate_hz)), rail_bounds=load_rail_bounds()),
        samples_per_step=per_step,
        max_queue_samples=None if lockstep else int(values['max_queue_s'] * rate_hz))
    pacing = PacingSettings(
        lockstep=lockstep, max_catch_up_s=values['max_catch_up_s'],
        max_catch_up_rate=values['max_catch_up_rate'], batch_steps=values['batch_steps'],
        stamps_on_ros_clock=values['stamp_source'] == 'ros_clock',
        match_timeout_s=values['match_timeout_s'],
        lockstep_batch_steps=values['lockstep_batch_steps'], tick_steps=values['tick_steps'])
    runtime = SimulatorRuntime(follower=follower, inputs=inputs, pacing=pacing, **ports)
    runtime.ramp_s = values['stiffness_ramp_s']
    return runtime
