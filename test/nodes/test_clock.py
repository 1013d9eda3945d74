"""Graph tests of simulation time: the simulator's ``/clock`` and nodes using sim time.

rclpy's TimeSource subscribes to ``/clock`` best effort, depth 1 (``nodes.common.CLOCK_QOS``),
and the simulator publishes with that profile, as rclcpp's ClockQoS and ``ros2 bag play`` do (a
default-QoS, reliable subscriber does not match it). The expected clock values are the step
records' own ``sim_time_s``: step n ends at n ms (1 ms output step of config/vehicle.yaml),
plus, with ``stamp_source: ros_clock``, the simulator's wall-clock time at its first step.
"""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from railvib_ros.protocol import graph
from railvib_ros.nodes.common import CLOCK_QOS
from railvib_ros.protocol.step_record import decode_records

SIM = graph.SIMULATOR_NODE
TRACK = graph.TRACK_NODE
STEP_NS = 1_000_000  # output step of the default vehicle settings (1 ms)


class ClockReader:
    """``/clock`` times (ns) received by a subscription of the test process."""

    def __init__(self, node, qos) -> None:
        self.times_ns: list[int] = []
        self._lock = threading.Lock()
        self.subscription = node.create_subscription(Clock, graph.CLOCK_TOPIC, self._on_clock,
                                                     qos)

    def _on_clock(self, message: Clock) -> None:
        with self._lock:
            self.times_ns.append(message.clock.sec * 1_000_000_000 + message.clock.nanosec)

    def times(self) -> np.ndarray:
        with self._lock:
            return np.array(self.times_ns, dtype=np.int64)


# the last stream samples are the rail reconstruction's look-ahead: no step ends there
LAST = 1500  # steps of a 1.5 s stream (its end flushed)


def _no_tracebacks(runner) -> None:
    for node in runner.nodes.values():
        assert 'Traceback' not in node.stderr(), node.stderr()


@pytest.mark.parametrize('stamp_source', ['simulation', 'ros_clock'])
def test_clock_carries_the_step_times(graph_runner, probe, stamp_source):
    # lock-step, 1.5 s of stream: exactly 1500 steps but the look-ahead's, then the model
    # (and its clock) stop
    time_source = ClockReader(probe.node, CLOCK_QOS)  # what rclpy's TimeSource uses
    deep = ClockReader(probe.node, QoSProfile(depth=2000,
                                              reliability=ReliabilityPolicy.BEST_EFFORT))
    started_ns = time.time_ns()
    graph_runner.start(SIM, parameters={'pacing': 'lockstep', 'publish_clock': True,
                                        'publish_per_wheel': False,
                                        'stamp_source': stamp_source})
    probe.wait_until(lambda: all(reader.subscription.get_publisher_count() >= 1
                                 for reader in (time_source, deep)), timeout_s=30.0)
    graph_runner.start(TRACK, parameters={'duration_s': 1.5, 'rate_scale': 2.0})
    probe.wait_until(lambda: len(probe.steps) >= LAST, timeout_s=30.0)
    probe.wait(0.5)
    records = decode_records(probe.records())
    np.testing.assert_array_equal(records.step_index, np.arange(1, LAST + 1))
    step_ns = np.round(records.time_s * 1e9).astype(np.int64)
    np.testing.assert_array_equal(step_ns, STEP_NS * np.arange(1, LAST + 1))  # 1 ms apart
    # /clock n is the end time of step n. Best effort: a message may be lost (bursts of them on
    # a loaded host), so compare the received ones with the records of the same step, and
    # require most of them; the last is repeated while the model waits for input (so a lost
    # one is made good)
    clock = deep.times()
    assert np.all(np.diff(clock) >= 0)
    assert np.count_nonzero(clock == clock.max()) >= 2
    clock = np.unique(clock)
    assert len(clock) >= 0.5 * LAST
    # ros_clock: the times are shifted by the wall time at step 0 (the last step's is received
    # below); simulation: by nothing
    offset = clock.max() - LAST * STEP_NS if stamp_source == 'ros_clock' else 0
    if stamp_source == 'ros_clock':
        assert started_ns < offset < time.time_ns()
    clock = clock - offset
    index = clock // STEP_NS
    np.testing.assert_array_equal(clock % STEP_NS, 0)
    assert index.min() >= 1 and index.max() == LAST  # the last step's time
    np.testing.assert_array_equal(clock, step_ns[index - 1])
    # a TimeSource-QoS reader (depth 1) gets the clock too: a subset, in order
    times = time_source.times() - offset
    assert len(times) > 0 and np.all(np.diff(times) >= 0) and np.all(np.isin(times, step_ns))
    assert graph_runner.stop() == {TRACK: 0, SIM: 0}
    _no_tracebacks(graph_runner)


@pytest.mark.parametrize('pacing', ['realtime', 'lockstep'])
def test_simulator_on_its_own_sim_time_keeps_stepping(graph_runner, probe, pacing):
    # the simulator's TimeSource follows the /clock it publishes itself; nothing it does may
    # wait on that clock (its stepping is on the wall clock or on the input, its status timer
    # on the steady clock)
    clock = ClockReader(probe.node, QoSProfile(depth=2000,
                                               reliability=ReliabilityPolicy.BEST_EFFORT))
    graph_runner.start(SIM, parameters={'pacing': pacing, 'publish_clock': True,
                                        'use_sim_time': True, 'publish_per_wheel': False})
    probe.wait_until(lambda: clock.subscription.get_publisher_count() >= 1, timeout_s=30.0)
    graph_runner.start(TRACK, parameters={'duration_s': 1.5, 'rate_scale': 1.0})
    probe.wait_until(lambda: len(probe.steps) >= LAST, timeout_s=30.0)
    probe.wait_until(lambda: probe.statuses and probe.statuses[-1]['steps'] >= LAST,
                     timeout_s=10.0)
    records = decode_records(probe.records())
    np.testing.assert_array_equal(records.step_index, np.arange(1, LAST + 1))
    # and it published its clock all along, up to the last step
    probe.wait_until(lambda: len(clock.times()) and clock.times()[-1] == LAST * STEP_NS,
                     timeout_s=10.0)
    assert len(clock.times()) >= 0.5 * LAST  # best effort: bursts may be lost under load
    assert graph_runner.stop() == {TRACK: 0, SIM: 0}
    _no_tracebacks(graph_runner)


def test_a_sim_time_node_follows_the_published_clock(graph_runner, probe):
    node = probe.node
    node.set_parameters([Parameter('use_sim_time', value=True)])
    assert node.get_clock().now().nanoseconds == 0  # no /clock yet: sim time starts at 0
    graph_runner.start(SIM, parameters={'pacing': 'lockstep', 'publish_clock': True,
                                        'publish_per_wheel': False,
                                        'stamp_source': 'simulation'})
    probe.wait_until(lambda: node.count_publishers(graph.CLOCK_TOPIC) >= 1, timeout_s=30.0)
    # lock-step at 0.5x real time: 2 s of model time over 4 s of wall time
    graph_runner.start(TRACK, parameters={'duration_s': 2.0, 'rate_scale': 0.5})
    probe.wait_until(lambda: len(probe.steps) >= 200, timeout_s=30.0)
    seen = []
    while len(probe.steps) < 2000:
        now_ns = node.get_clock().now().nanoseconds
        latest_ns = STEP_NS * len(probe.steps)
        seen.append((now_ns, latest_ns))
        probe.wait(0.1)
        assert len(seen) < 300, 'the stream did not finish'
    now, latest = np.array(seen).T
    # the node's time is the model's: advancing, a whole number of steps, never ahead of the
    # steps already received (plus the one in flight), and not far behind them
    assert np.all(np.diff(now) >= 0) and now[-1] - now[0] >= 1_000_000_000
    assert np.all(now % STEP_NS == 0)
    # the probe's single executor may handle /clock before the step records of the same
    # moment (or after): once its time source has caught up with the stream (a loaded host
    # starts it up to ~0.6 s behind), the two agree to within a few hundred steps
    settled = slice(len(seen) // 2, None)
    assert np.all(np.abs(latest - now)[settled] <= 500 * STEP_NS)
    # model time runs at half the wall-clock rate here: a wall clock would have gone further
    assert now[-1] - now[0] < 0.75 * 0.1e9 * (len(seen) - 1)
    # the stream is over: lock-step stops, and so does the node's time, at the last step
    probe.wait(0.5)
    final = node.get_clock().now().nanoseconds
    assert 1990 * STEP_NS <= final <= 2000 * STEP_NS
    probe.wait(0.5)
    assert node.get_clock().now().nanoseconds == final
    assert graph_runner.stop() == {TRACK: 0, SIM: 0}
    _no_tracebacks(graph_runner)
