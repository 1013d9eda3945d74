"""railvib_ros.analysis.bag_summary.coverage_lines: what a bag's steps leave out."""
from __future__ import annotations

import numpy as np

from railvib_ros.analysis.bag_summary import coverage_lines
from railvib_ros.protocol.step_record import decode_records, FIELD_COUNT, STEP_FIELDS

STEP_S = 0.001


def _records(runs: list[np.ndarray]):
    rows = []
    for run_id, steps in enumerate(runs, start=1):
        block = np.zeros((steps.size, FIELD_COUNT))
        block[:, STEP_FIELDS.index('step_index')] = steps
        block[:, STEP_FIELDS.index('sim_time_s')] = steps * STEP_S
        block[:, STEP_FIELDS.index('run_id')] = run_id
        rows.append(block)
    return decode_records(np.vstack(rows))


def test_a_whole_run_of_the_whole_stream_is_covered():
    records = _records([np.arange(1, 10_001)])
    assert coverage_lines(records, 10.0, STEP_S) == []
    assert coverage_lines(records, None, STEP_S) == []   # no stream in the bag
    assert coverage_lines(records, 10.5, STEP_S) == []   # a stream stopped lead_s ahead


def test_steps_missing_inside_a_run_and_track_never_simulated_are_said():
    # a simulator killed after 617 steps, a new one joined 4.6 s later for 6 654 steps; the
    # recorder lost 10 steps of the second run
    second = np.delete(np.arange(1, 6655), np.arange(100, 110))
    lines = coverage_lines(_records([np.arange(1, 618), second]), 11.9, STEP_S)
    assert lines[0] == ('coverage: 10 step(s) of simulator run 2 are not in the bag (the '
                        'recording has gaps)')
    assert lines[1].startswith('coverage: 4.639 s of the 11.900 s of track streamed were never '
                               'simulated (2 simulator run(s)')
