"""The real-time schedule (railvib_ros.runtime.pacing) on a simulated clock: deadlines, overruns,
the catch-up rate limit, skips, restarts."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.runtime.pacing import RealTimeSchedule

STEP_S = 1e-3


class FakeClock:
    """Time that moves only when the loop sleeps or a step costs (or a stall is injected)."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def now(self) -> float:
        return self.now_s

    def sleep(self, seconds: float) -> None:
        self.now_s += seconds


def _run(clock: FakeClock, schedule: RealTimeSchedule, steps: int, *, step_cost_s: float,
         stall_at: int | None = None, stall_s: float = 0.0) -> np.ndarray:
    """Take ``steps`` steps; return the times they were taken at."""
    taken = []
    for index in range(steps):
        schedule.wait_for_next()
        if index == stall_at:
            clock.now_s += stall_s  # the host took the machine away
        taken.append(clock.now())
        schedule.stepped()
        clock.now_s += step_cost_s
    return np.array(taken)


def _schedule(clock: FakeClock, *, rate: float = 2.0, max_catch_up_s: float = 1.0):
    return RealTimeSchedule(step_s=STEP_S, max_catch_up_s=max_catch_up_s,
                            max_catch_up_rate=rate, now=clock.now, sleep=clock.sleep)


def test_on_time_steps_are_one_step_apart_on_absolute_deadlines():
    clock = FakeClock()
    schedule = _schedule(clock)
    taken = _run(clock, schedule, 1000, step_cost_s=0.2 * STEP_S)
    np.testing.assert_allclose(np.diff(taken), STEP_S, atol=1e-12)
    assert taken[-1] == pytest.approx(1.0)  # no drift: deadlines are absolute
    assert schedule.counters.overruns == 0 and schedule.counters.skipped_deadlines == 0


@pytest.mark.parametrize('rate', [2.0, 4.0])
def test_after_a_stall_the_loop_catches_up_no_faster_than_the_rate(rate):
    clock = FakeClock()
    schedule = _schedule(clock, rate=rate)
    taken = _run(clock, schedule, 2000, step_cost_s=0.1 * STEP_S, stall_at=500, stall_s=0.3)
    spacing = np.diff(taken[501:])
    assert spacing.min() == pytest.approx(STEP_S / rate)  # the burst is rate-limited
    # 0.3 s behind, gaining (1 - 1/rate) ms per step: caught up after 0.3 / (1 - 1/rate) s
    behind = taken - STEP_S * np.arange(1, taken.size + 1)
    caught_up = np.flatnonzero(behind[501:] < 1e-9)[0]
    assert caught_up == pytest.approx(300 / (1 - 1 / rate), abs=2)
    assert schedule.counters.overruns == 1  # one episode
    assert schedule.counters.skipped_deadlines == 0
    assert schedule.counters.max_lateness_s == pytest.approx(0.3, abs=STEP_S)


def test_beyond_max_catch_up_the_missed_deadlines_are_skipped():
    clock = FakeClock()
    schedule = _schedule(clock, max_catch_up_s=0.1)
    skipped = []
    for index in range(1000):
        skipped.append(schedule.wait_for_next())
        if index == 100:
            clock.now_s += 0.5
        schedule.stepped()
    assert skipped.count(True) == 1 and skipped.index(True) == 101
    # 0.5 s of deadlines given up (less the half step the rate limit waited first)
    assert schedule.counters.skipped_deadlines == pytest.approx(500, abs=1)


def test_a_restart_begins_the_schedule_from_now():
    clock = FakeClock()
    schedule = _schedule(clock)
    _run(clock, schedule, 10, step_cost_s=0.0)
    clock.now_s += 5.0  # waited for input
    schedule.restart()
    taken = _run(clock, schedule, 10, step_cost_s=0.0)
    np.testing.assert_allclose(taken - taken[0], STEP_S * np.arange(10), atol=1e-12)
    assert schedule.counters.overruns == 0


def test_a_tick_of_several_steps_is_due_at_its_last_steps_deadline():
    clock = FakeClock()
    schedule = _schedule(clock)
    woken = []
    for _ in range(100):
        schedule.wait_for_next(10)
        woken.append(clock.now())
        schedule.stepped()
    np.testing.assert_allclose(np.diff(woken), 10 * STEP_S, atol=1e-12)
    assert woken[-1] == pytest.approx(1.0)      # 1000 steps in 1 s of the clock
    assert max(schedule.counters.lateness_s) == pytest.approx(0.0, abs=1e-12)


def test_steps_a_tick_did_not_take_are_due_again_at_once():
    clock = FakeClock()
    schedule = _schedule(clock)
    schedule.wait_for_next(10)
    schedule.stepped(short_steps=4)             # only 6 steps' input was there
    schedule.wait_for_next(10)
    assert clock.now() == pytest.approx(16 * STEP_S)   # the 16th step's deadline
