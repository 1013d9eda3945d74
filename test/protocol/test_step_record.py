"""The aggregated per-step record round-trips every output."""
from __future__ import annotations

import numpy as np

from railvib_ros.model.outputs import StepResult
from railvib_ros.protocol.step_record import (
    decode_records, encode_record, FIELD_COUNT, KNOWN_LABELS, LEGACY_FIELDS_LABEL, STEP_FIELDS,
    upgraded_rows)


def test_record_round_trip():
    assert FIELD_COUNT == 36 == len(set(STEP_FIELDS))
    rng = np.random.default_rng(3)
    result = StepResult(time_s=0.123, hub_acceleration_m_per_s2=rng.normal(size=8),
                        contact_force_n=rng.uniform(0, 1e5, size=8),
                        contact_lost=np.arange(8) % 3 == 0,
                        floor_acceleration_m_per_s2=rng.normal(size=3))
    row = encode_record(result, step_index=123, stiffness_n_per_m=1e8, damping_n_s_per_m=2e4,
                        starved=True, out=np.empty(FIELD_COUNT), segment=2, bridged=True,
                        under_sampled=True, run_id=2 ** 52 - 1)
    records = decode_records(np.vstack([row, row]))
    assert records.step_index.tolist() == [123, 123]
    np.testing.assert_array_equal(records.hub_acceleration_m_per_s2[1],
                                  result.hub_acceleration_m_per_s2)
    np.testing.assert_array_equal(records.contact_force_n[0], result.contact_force_n)
    np.testing.assert_array_equal(records.contact_lost[0], result.contact_lost)
    np.testing.assert_array_equal(records.floor_acceleration_m_per_s2[0],
                                  result.floor_acceleration_m_per_s2)
    assert records.stiffness_n_per_m[0] == 1e8 and records.starved.all()
    assert records.time_s[0] == 0.123
    assert records.segment.tolist() == [2, 2] and records.bridged.all()
    assert records.under_sampled.all()
    assert records.run_id.tolist() == [2 ** 52 - 1] * 2   # exact in a double


def test_records_of_the_older_layouts_read_with_under_sampled_0():
    # step/v1 and 0.1's records (35 fields: everything but under_sampled, run_id last)
    v1_fields = LEGACY_FIELDS_LABEL.removeprefix('step:').split(',')
    assert v1_fields == [name for name in STEP_FIELDS if name != 'under_sampled']
    assert KNOWN_LABELS['step/v1'] == KNOWN_LABELS[LEGACY_FIELDS_LABEL] == 35
    rows = np.arange(2 * 35, dtype=float).reshape(2, 35)
    for label in ('step/v1', LEGACY_FIELDS_LABEL):
        records = decode_records(upgraded_rows(rows, label))
        assert not records.under_sampled.any()
        assert records.run_id.tolist() == [34, 69] and records.bridged.all()
        np.testing.assert_array_equal(records.time_s, [0, 35])
