"""The real-time schedule of the simulator's stepping loop (no ROS; the clock is injected).

Steps are due on absolute deadlines ``step_s`` apart, so lateness does not accumulate; a wake
may take several steps at once (a *tick*: its deadline is that of its last step). A late
loop catches up, but no faster than ``max_catch_up_rate`` x real time (a burst as fast as the
loop goes overruns the queue of a depth-10 subscriber); an episode of being more than one step
late is one overrun. A loop more than ``max_catch_up_s`` late skips the missed deadlines
(counted) instead of catching up. After a wait for input the schedule restarts from now: model
time waits for the track, it is never stepped on invented rail.
"""
from __future__ import annotations

import collections
from dataclasses import dataclass, field
from typing import Callable

__all__ = ['RealTimeSchedule', 'ScheduleCounters']


@dataclass
class ScheduleCounters:
    """What the schedule counts (the simulator's status reports them)."""

    overruns: int = 0              # episodes of falling more than one step behind
    skipped_deadlines: int = 0     # deadlines given up beyond max_catch_up_s (no step lost)
    max_lateness_s: float = 0.0
    lateness_s: collections.deque = field(
        default_factory=lambda: collections.deque(maxlen=20000))


class RealTimeSchedule:
    """Deadlines of the real-time loop.

    Args:
        step_s: the output step (s).
        max_catch_up_s: a loop later than this skips the missed deadlines.
        max_catch_up_rate: catching up runs at most this many times real time.
        now: a monotonic clock (s); ``sleep``: waits that long (s).
    """

    def __init__(self, *, step_s: float, max_catch_up_s: float, max_catch_up_rate: float,
                 now: Callable[[], float], sleep: Callable[[float], None]) -> None:
        self._step_s = step_s
        self._max_catch_up_s = max_catch_up_s
        self._min_interval_s = step_s / max_catch_up_rate
        self._now = now
        self._sleep = sleep
        self.counters = ScheduleCounters()
        self._deadline = self._stepped_at = now()
        self._late = False

    def wait_for_next(self, steps: int = 1) -> bool:
        """Sleep until the next ``steps`` steps are due (or may be taken, when catching up);
        return True if deadlines were skipped (model time has fallen behind the wall clock)."""
        counters = self.counters
        self._deadline += steps * self._step_s
        remaining = max(self._deadline,
                        self._stepped_at + steps * self._min_interval_s) - self._now()
        if remaining > 0:
            self._sleep(remaining)
        lateness = self._now() - self._deadline
        counters.lateness_s.append(lateness)
        counters.max_lateness_s = max(counters.max_lateness_s, lateness)
        if lateness > self._step_s and not self._late:
            counters.overruns += 1
        self._late = lateness > self._step_s
        if lateness <= self._max_catch_up_s:
            return False
        skipped = int(lateness / self._step_s)
        counters.skipped_deadlines += skipped
        self._deadline += skipped * self._step_s
        return True

    def stepped(self, short_steps: int = 0) -> None:
        """The steps were taken now (catching up is paced from here); ``short_steps`` of those
        waited for were not (the input ran short): they are due again at once."""
        self._stepped_at = self._now()
        self._deadline -= short_steps * self._step_s

    def restart(self) -> None:
        """Input is back after a wait: the schedule starts again from now."""
        self._deadline = self._now()
