"""The result types: a run's rows and its steps are the same outputs, runs join in order."""
from __future__ import annotations

import numpy as np

from railvib_ros.model.outputs import FLOOR_POINT_NAMES, OUTPUT_FIELDS, RunResult, StepResult


def _step(index: int) -> StepResult:
    return StepResult(time_s=index * 1e-3, step_index=index,
                      hub_acceleration_m_per_s2=np.arange(8.0) + index,
                      contact_force_n=np.full(8, 1000.0 * index),
                      contact_lost=np.arange(8) == index % 8,
                      floor_acceleration_m_per_s2=np.array([0.1, 0.2, 0.3]) * index)


def test_steps_become_rows_and_rows_become_the_same_steps():
    steps = [_step(index) for index in range(1, 6)]
    run = RunResult.of_steps(steps)
    assert run.hub_acceleration_m_per_s2.shape == (5, 8) and run.contact_lost.dtype == bool
    again = run.steps(last_step_index=5)
    for original, row in zip(steps, again):
        assert row.step_index == original.step_index and row.time_s == original.time_s
        for name in OUTPUT_FIELDS:
            np.testing.assert_array_equal(getattr(row, name), getattr(original, name))


def test_an_empty_run_has_the_widths_of_the_outputs():
    empty = RunResult.of_steps([])
    assert empty.time_s.shape == (0,) and empty.contact_force_n.shape == (0, 8)
    assert empty.floor_acceleration_m_per_s2.shape == (0, len(FLOOR_POINT_NAMES))


def test_joined_runs_are_the_run_of_all_their_steps():
    steps = [_step(index) for index in range(1, 8)]
    parts = [RunResult.of_steps(steps[:2]), RunResult.of_steps([]), RunResult.of_steps(steps[2:])]
    joined, whole = RunResult.joined(parts), RunResult.of_steps(steps)
    for name in OUTPUT_FIELDS:
        np.testing.assert_array_equal(getattr(joined, name), getattr(whole, name))
    assert RunResult.joined(parts[:1]) is parts[0]      # one part: not copied
    assert len(RunResult.joined([]).time_s) == 0
