"""The aggregated per-step record round-trips every output."""
from __future__ import annotations

import numpy as np

from railvib_ros.model.outputs import StepResult
from railvib_ros.protocol.step_record import (
    decode_records, encode_record, FIELD_COUNT, STEP_FIELDS)


def test_record_round_trip():
    assert FIELD_COUNT == 35 == len(set(STEP_FIELDS))
    rng = np.random.default_rng(3)
    result = StepResult(time_s=0.123, hub_acceleration_m_per_s2=rng.normal(size=8),
                        contact_force_n=rng.uniform(0, 1e5, size=8),
                        contact_lost=np.arange(8) % 3 == 0,
                        floor_acceleration_m_per_s2=rng.normal(size=3))
    row = encode_record(result, step_index=123, stiffness_n_per_m=1e8, damping_n_s_per_m=2e4,
                        starved=True, out=np.empty(FIELD_COUNT), segment=2, bridged=True,
                        run_id=2 ** 52 - 1)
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
    assert records.run_id.tolist() == [2 ** 52 - 1] * 2   # exact in a double
