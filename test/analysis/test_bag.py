"""Reading step records back from MCAP and sqlite3 bags; segmentation at Ks3 changes."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.analysis.bag import output_step_s, read_step_records, read_step_rows, segments
from railvib_ros.errors import InputFileError
from railvib_ros.protocol.step_record import (
    decode_records, FIELD_COUNT, LEGACY_FIELDS_LABEL, STEP_FIELDS)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_bag_round_trip_is_exact(tmp_path, offline_rows, bag_writer, storage) -> None:
    bag = bag_writer(tmp_path / 'run', offline_rows, storage=storage)
    np.testing.assert_array_equal(read_step_rows(bag), offline_rows)
    records = read_step_records(bag)
    assert output_step_s(records) == pytest.approx(1e-3)
    np.testing.assert_array_equal(records.step_index, np.arange(1, 751))


@pytest.mark.parametrize('label', ['step/v1', LEGACY_FIELDS_LABEL])
def test_a_bag_of_an_older_layout_reads_with_under_sampled_0(tmp_path, offline_rows, bag_writer,
                                                             label) -> None:
    # 0.2's and 0.1's simulators wrote 35 fields (no under_sampled before run_id)
    rows = offline_rows.copy()
    flag = STEP_FIELDS.index('under_sampled')
    rows[::3, flag] = 1.0
    bag = bag_writer(tmp_path / 'old', np.delete(rows, flag, axis=1), label=label)
    read = read_step_rows(bag)
    assert not read[:, flag].any()
    np.testing.assert_array_equal(np.delete(read, flag, axis=1), np.delete(rows, flag, axis=1))


def test_segments_split_at_the_ks3_change(offline_rows) -> None:
    found = segments(decode_records(offline_rows))
    assert [(s.start, s.stop, s.stiffness_n_per_m) for s in found] == [
        (0, 400, 2.0e6), (400, 750, 3.0e6)]


def test_segments_split_at_a_restart(offline_rows) -> None:
    rows = np.vstack([offline_rows[:100], offline_rows[:50]])     # step index goes back
    assert [(s.start, s.stop) for s in segments(decode_records(rows))] == [(0, 100), (100, 150)]


def test_missing_topic_and_bag_are_one_line_errors(tmp_path, offline_rows, bag_writer) -> None:
    bag = bag_writer(tmp_path / 'other', offline_rows[:5], topic='/elsewhere')
    with pytest.raises(InputFileError, match='no topic /railvib/vehicle/step.*/elsewhere'):
        read_step_rows(bag)
    with pytest.raises(InputFileError, match='no such bag'):
        read_step_rows(tmp_path / 'absent')
    bag = bag_writer(tmp_path / 'short', offline_rows[:, :10][:3])
    with pytest.raises(InputFileError, match='10 values'):
        read_step_rows(bag)


def test_a_ramp_is_one_transition_segment() -> None:
    # 100 steps at 1e8, a ramp of 4 stages of 5 steps, then 100 steps at 2e8: three segments,
    # the middle one a transition; a lone change is not
    stiffness = np.concatenate([np.full(100, 1e8), np.repeat(1e8 * 2 ** (np.arange(1, 4) / 4), 5),
                                np.full(100, 2e8)])
    rows = np.zeros((stiffness.size, FIELD_COUNT))
    rows[:, STEP_FIELDS.index('step_index')] = np.arange(1, stiffness.size + 1)
    rows[:, STEP_FIELDS.index('sim_time_s')] = 1e-3 * np.arange(1, stiffness.size + 1)
    rows[:, STEP_FIELDS.index('elastic_layer_stiffness_n_per_m')] = stiffness
    found = segments(decode_records(rows), transition_steps=10)
    assert [(s.start, s.stop, s.transition) for s in found] == [
        (0, 100, False), (100, 115, True), (115, 215, False)]
    assert [(s.start, s.stop) for s in segments(decode_records(rows))] == [
        (0, 100), (100, 105), (105, 110), (110, 115), (115, 215)]


def test_stream_segments_split_and_settle() -> None:
    # two stream segments of 300 steps: each begins with 100 settling steps, not analysed
    rows = np.zeros((600, FIELD_COUNT))
    rows[:, STEP_FIELDS.index('step_index')] = np.arange(1, 601)
    rows[:, STEP_FIELDS.index('sim_time_s')] = 1e-3 * np.arange(1, 601)
    rows[:, STEP_FIELDS.index('elastic_layer_stiffness_n_per_m')] = 1e8
    rows[300:, STEP_FIELDS.index('segment')] = 1
    found = segments(decode_records(rows), settle_steps=100)
    assert [(s.start, s.stop, s.transition) for s in found] == [
        (0, 100, True), (100, 300, False), (300, 400, True), (400, 600, False)]


def test_two_runs_in_one_bag_are_read_run_by_run(tmp_path, offline_rows, bag_writer) -> None:
    # a second simulator in the domain (or a restarted one) publishes its own run id: the
    # reader keeps each run whole, in the order the runs first appear, and splits them
    first, second = offline_rows[:100].copy(), offline_rows[:60].copy()
    first[:, STEP_FIELDS.index('run_id')] = 7
    second[:, STEP_FIELDS.index('run_id')] = 3
    mixed = np.vstack([first[:40], second[:30], first[40:], second[30:]])   # interleaved
    rows = read_step_rows(bag_writer(tmp_path / 'two', mixed))
    np.testing.assert_array_equal(rows[:, STEP_FIELDS.index('run_id')], [7] * 100 + [3] * 60)
    found = segments(decode_records(rows))
    assert [(s.start, s.stop) for s in found] == [(0, 100), (100, 160)]
