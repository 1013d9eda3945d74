"""Flow control of the graph: consumers report how far they are, producers keep a bounded lead.

Every consumer publishes a progress report (JSON in std_msgs/String on the absolute topic
``/railvib/progress``, :data:`railvib_ros.protocol.graph.PROGRESS_TOPIC`, ~100 times a second,
a real-time simulator 10 times):

- a simulator: the stream it steps on and the index of the last stream sample it has taken,
  ``{"node": "/car1/vehicle_simulator", "stream": "<id>", "consumed": 1234}``;
- a recorder: per recorded step topic, the run id and the step index of the last record it
  has received, and per recorded stamped topic (the per-wheel outputs) the header stamp of
  the last message (ns), ``{"node": "/bag_recorder", "steps": {"/car1/railvib/vehicle/step":
  [run_id, 1234]}, "stamps": {"/car1/railvib/vehicle/contact_force/axle1_left": 1234000000}}``.

The generator sends a sample only while it is at most a window ahead of the slowest simulator
that reports on its stream; a lock-step simulator takes a step only while it is at most a
window ahead of the slowest recorder that reports receiving its records, on the step topic
and on every per-wheel topic (by the stamps it gave them). So a lock-step run
goes as fast as the slowest node, and nothing overflows a queue: no message is dropped for
any speed. Reports older than :data:`FRESH_S` are ignored, so a consumer that dies stops
holding the graph back. No ROS import here (the nodes adapt it).
"""
from __future__ import annotations

import json
import threading
from dataclasses import dataclass, field

__all__ = ['FRESH_S', 'OUTPUT_WINDOW_STEPS', 'ProgressBook', 'REALTIME_REPORT_PERIOD_S',
           'recorder_report', 'REPEAT_S', 'REPORT_PERIOD_S', 'simulator_report']

FRESH_S = 2.0
"""A consumer's report counts this long (s, steady clock) after it arrived."""
REPORT_PERIOD_S = 0.01
"""Consumers look at their progress this often (s) and report it when it moved."""
REALTIME_REPORT_PERIOD_S = 0.1
"""... a real-time simulator this often (s): its generator streams ``lead_s`` (0.5 s) ahead,
far more than the lag of a report, and a report costs the executor's timer dispatch (~0.3 ms
of CPU: 100 a second were 3 % of a core)."""
REPEAT_S = 0.5
"""... and at least this often (s), so that their reports stay fresh while they wait."""
OUTPUT_WINDOW_STEPS = 2000
"""A lock-step simulator is at most this many steps ahead of a recorder of its records: well
inside the 5 000-deep queues (config/nodes.yaml qos_depth), so none overflows."""


def simulator_report(node: str, stream_id: str, consumed_index: int) -> str:
    """A simulator's progress report (module docstring)."""
    return json.dumps({'node': node, 'stream': stream_id, 'consumed': consumed_index})


def recorder_report(node: str, steps: dict[str, tuple[int, int]],
                    stamps: dict[str, int] | None = None) -> str:
    """A recorder's progress report: step topic -> (run id, last step index received);
    stamped topic -> the last stamp received (ns)."""
    return json.dumps({'node': node, 'steps': {topic: list(last) for topic, last in
                                               steps.items()}, 'stamps': stamps or {}})


@dataclass
class ProgressBook:
    """The latest report of every consumer, with the (steady-clock) time it arrived.

    Thread-safe: reports arrive on the executor's thread while a worker thread asks; a
    report from a new consumer inserted while a question iterates the book would raise
    "dictionary changed size during iteration" in the worker, which ends the node (exit 1).
    """

    _consumed: dict[str, tuple[str, int, float]] = field(default_factory=dict)
    _received: dict[str, tuple[dict[str, tuple[int, int]], float]] = field(
        default_factory=dict)
    _stamps: dict[str, tuple[dict[str, int], float]] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def add(self, text: str, now_s: float) -> bool:
        """Take one report; False (and nothing kept) if it is not a valid one."""
        try:
            report = json.loads(text)
            node = str(report['node'])
            if 'consumed' in report:
                consumed = (str(report['stream']), int(report['consumed']), now_s)
                with self._lock:
                    self._consumed[node] = consumed
            else:
                received = ({str(topic): (int(run), int(index)) for topic,
                             (run, index) in report['steps'].items()}, now_s)
                stamps = ({str(topic): int(stamp) for topic, stamp
                           in report.get('stamps', {}).items()}, now_s)
                with self._lock:
                    self._received[node] = received
                    self._stamps[node] = stamps
        except (ValueError, TypeError, KeyError, AttributeError):
            return False
        return True

    def consumed(self, stream_id: str, now_s: float) -> int | None:
        """The least sample index of ``stream_id`` consumed by a fresh reporter; None if no
        fresh reporter is on that stream."""
        with self._lock:
            reports = tuple(self._consumed.values())
        indices = [index for stream, index, at in reports
                   if stream == stream_id and now_s - at <= FRESH_S]
        return min(indices) if indices else None

    def received(self, topic: str, run_id: int, now_s: float) -> int | None:
        """The least step index of run ``run_id`` on ``topic`` received by a fresh recorder
        that reports it; None if none does."""
        with self._lock:
            reports = tuple(self._received.values())
        indices = [steps[topic][1] for steps, at in reports
                   if now_s - at <= FRESH_S and topic in steps and steps[topic][0] == run_id]
        return min(indices) if indices else None

    def stamp(self, topic: str, since_ns: int, now_s: float) -> int | None:
        """The least last stamp on ``topic`` among the fresh recorders that report one of at
        least ``since_ns`` (a stamp of this run: an earlier one is another run's); None if
        none does."""
        with self._lock:
            reports = tuple(self._stamps.values())
        stamps = [stamps[topic] for stamps, at in reports
                  if now_s - at <= FRESH_S and stamps.get(topic, -1) >= since_ns]
        return min(stamps) if stamps else None
