"""The aggregated per-step record: every output of one model step in one flat array.

The simulator publishes it as std_msgs/Float64MultiArray on the step topic (one message per
1 ms step), the recorder stores it, and the bag analysis decodes it with
:func:`decode_records`. The message's one dimension is labelled with the short layout id
:data:`LAYOUT_LABEL` (``step/v2``: these 36 fields in this order; another layout gets another
id), and the field names go once, latched, on the step-layout topic as :data:`LAYOUT_JSON`,
which the recorder records too: a bag describes itself at ~350 bytes per step, where the
field names in every message (0.1's label :data:`LEGACY_FIELDS_LABEL`, still read) cost ~1 175.
Records of the older layouts (``step/v1`` and 0.1's, 35 fields: no ``under_sampled``) are read
with it 0 (:func:`upgraded_rows`). Layout (:data:`STEP_FIELDS`, 36 values):

====  =======================================================================
0     sim_time_s: model time at the end of the step (s)
1     step_index: steps since the simulator started
2     elastic_layer_stiffness_n_per_m: Ks3 in effect for this step (N/m)
3     elastic_layer_damping_n_s_per_m: Cs3 in effect (N·s/m)
4-11  hub_accel_<wheel>_m_per_s2: hub vertical accelerations (m/s², up positive)
12-19 contact_force_<wheel>_n: total wheel-rail contact forces (N, ≥ 0)
20-27 contact_lost_<wheel>: 1 where the wheel is off the rail, else 0
28-30 car_floor_{front,centre,rear}_m_per_s2: car floor vertical accelerations (m/s²)
31    starved: 1 on the first step after the simulator had to wait for track input (real time
      was lost there: the stamps go on 1 ms apart, the wall clock did not), else 0
32    segment: the stream segment (0, 1, …): a new one begins where the stream restarted or
      moved, and the model started again at rest there (:mod:`railvib_ros.protocol.stream`)
33    bridged: 1 where the step's rail was partly synthesised (a short gap in the stream
      bridged, or the end of a segment continued past its last sample), else 0
34    under_sampled: 1 where the step is within reach of rail content its input rate cannot
      carry (an impact fed 1 sample a step: forces and accelerations may be off by more than
      2 % of P0; stream at the sub-step rate), else 0 (:mod:`railvib_ros.model.follower`)
35    run_id: a random integer drawn when the simulator started, the same on all its
      records: a restarted simulator, or a second one in the domain, is another run
====  =======================================================================
"""
from __future__ import annotations

import json
import struct
from dataclasses import dataclass

import numpy as np

from railvib_ros.model.wheels import WHEEL_NAMES
from railvib_ros.model.outputs import FLOOR_POINT_NAMES, ModelOutputs, StepResult

__all__ = ['BATCH_LABEL', 'decode_records', 'encode_record', 'FIELD_COUNT', 'KNOWN_LABELS',
           'LAYOUT_JSON', 'LAYOUT_LABEL', 'LEGACY_FIELDS_LABEL', 'run_and_step_of', 'STEP_FIELDS',
           'StepRecords', 'upgraded_rows']

_V1_FIELDS: tuple[str, ...] = (
    ('sim_time_s', 'step_index', 'elastic_layer_stiffness_n_per_m',
     'elastic_layer_damping_n_s_per_m')
    + tuple(f'hub_accel_{wheel}_m_per_s2' for wheel in WHEEL_NAMES)
    + tuple(f'contact_force_{wheel}_n' for wheel in WHEEL_NAMES)
    + tuple(f'contact_lost_{wheel}' for wheel in WHEEL_NAMES)
    + tuple(f'{point}_m_per_s2' for point in FLOOR_POINT_NAMES)
    + ('starved', 'segment', 'bridged', 'run_id'))
STEP_FIELDS: tuple[str, ...] = _V1_FIELDS[:-1] + ('under_sampled', 'run_id')
FIELD_COUNT = len(STEP_FIELDS)
LEGACY_FIELDS_LABEL = 'step:' + ','.join(_V1_FIELDS)
"""The label of 0.1's records (every field name in every message); read, no longer written."""
LAYOUT_LABEL = 'step/v2'
"""The label of each record's dimension: the layout's id."""
LAYOUT_JSON = json.dumps({'layout': LAYOUT_LABEL, 'fields': list(STEP_FIELDS)})
"""The layout's description, published latched on the step-layout topic (std_msgs/String)."""
KNOWN_LABELS: dict[str, int] = {LAYOUT_LABEL: FIELD_COUNT, 'step/v1': len(_V1_FIELDS),
                                LEGACY_FIELDS_LABEL: len(_V1_FIELDS)}
"""Labels of records this version reads, with their number of fields."""
BATCH_LABEL = 'batch'
"""A batch of records (the step-batch topic): two dimensions, ``batch`` (n records, stride
n·FIELD_COUNT) then :data:`LAYOUT_LABEL` (FIELD_COUNT values, stride FIELD_COUNT); the data
are the n records one after the other, in step order."""
_WHEELS = len(WHEEL_NAMES)
_ACCEL = slice(4, 4 + _WHEELS)
_FORCE = slice(_ACCEL.stop, _ACCEL.stop + _WHEELS)
_LOST = slice(_FORCE.stop, _FORCE.stop + _WHEELS)
_FLOOR = slice(_LOST.stop, _LOST.stop + len(FLOOR_POINT_NAMES))
_STARVED = STEP_FIELDS.index('starved')
_SEGMENT = STEP_FIELDS.index('segment')
_BRIDGED = STEP_FIELDS.index('bridged')
_UNDER_SAMPLED = STEP_FIELDS.index('under_sampled')
_RUN_ID = STEP_FIELDS.index('run_id')


def encode_record(result: StepResult, *, step_index: int, stiffness_n_per_m: float,
                  damping_n_s_per_m: float, starved: bool, out: np.ndarray, segment: int = 0,
                  bridged: bool = False, under_sampled: bool = False,
                  run_id: int = 0) -> np.ndarray:
    """Fill ``out`` (FIELD_COUNT floats) with one step's record and return it."""
    out[0] = result.time_s
    out[1] = step_index
    out[2] = stiffness_n_per_m
    out[3] = damping_n_s_per_m
    out[_ACCEL] = result.hub_acceleration_m_per_s2
    out[_FORCE] = result.contact_force_n
    out[_LOST] = result.contact_lost
    out[_FLOOR] = result.floor_acceleration_m_per_s2
    out[_STARVED] = float(starved)
    out[_SEGMENT] = segment
    out[_BRIDGED] = float(bridged)
    out[_UNDER_SAMPLED] = float(under_sampled)
    out[_RUN_ID] = run_id
    return out


def run_and_step_of(serialized: bytes) -> tuple[int, int]:
    """(run_id, step_index) of a CDR-serialised step record message, without deserialising
    it (the recorder's progress report): the data are the message's last FIELD_COUNT doubles.
    run_id is the last field of every layout; a message of an older layout (fewer fields: a
    0.2 simulator in the graph) gives its sim_time_s as the step index."""
    order = '<' if serialized[1:2] == b'\x01' else '>'  # CDR_LE / CDR_BE encapsulation
    data_start = len(serialized) - 8 * FIELD_COUNT
    (step_index,) = struct.unpack_from(order + 'd', serialized, data_start + 8)
    (run_id,) = struct.unpack_from(order + 'd', serialized, len(serialized) - 8)
    return int(run_id), int(step_index)


@dataclass(frozen=True)
class StepRecords(ModelOutputs[np.ndarray]):
    """Decoded records, one row per step, in the order given: the model's outputs
    (:class:`ModelOutputs`) and the record's other fields (see the module docstring)."""

    step_index: np.ndarray
    stiffness_n_per_m: np.ndarray
    damping_n_s_per_m: np.ndarray
    starved: np.ndarray
    segment: np.ndarray
    bridged: np.ndarray
    under_sampled: np.ndarray
    run_id: np.ndarray


def decode_records(rows: np.ndarray) -> StepRecords:
    """Split an (N, FIELD_COUNT) array of records into named columns.

    Raises:
        ValueError: if the rows do not have FIELD_COUNT columns.
    """
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    if rows.shape[1] != FIELD_COUNT:
        raise ValueError(f'step records have {FIELD_COUNT} fields, got {rows.shape[1]}')
    return StepRecords(time_s=rows[:, 0], step_index=rows[:, 1].astype(np.int64),
                       stiffness_n_per_m=rows[:, 2], damping_n_s_per_m=rows[:, 3],
                       hub_acceleration_m_per_s2=rows[:, _ACCEL],
                       contact_force_n=rows[:, _FORCE], contact_lost=rows[:, _LOST] > 0.5,
                       floor_acceleration_m_per_s2=rows[:, _FLOOR],
                       starved=rows[:, _STARVED] > 0.5,
                       segment=rows[:, _SEGMENT].astype(np.int64),
                       bridged=rows[:, _BRIDGED] > 0.5,
                       under_sampled=rows[:, _UNDER_SAMPLED] > 0.5,
                       run_id=rows[:, _RUN_ID].astype(np.int64))


def upgraded_rows(rows: np.ndarray, label: str) -> np.ndarray:
    """(N, FIELD_COUNT) records from (N, fields) records of the layout ``label`` (a key of
    :data:`KNOWN_LABELS`): the older layouts' rows get ``under_sampled`` 0 (their simulators
    did not tell)."""
    if KNOWN_LABELS[label] == FIELD_COUNT:
        return rows
    return np.insert(rows, _UNDER_SAMPLED, 0.0, axis=1)
