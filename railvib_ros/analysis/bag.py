"""Reading the simulator's step records from rosbag2 bags (sqlite3 or MCAP) with ``rosbags``.

Works on bags written by our recorder and by ``ros2 bag record`` of the step topic, or of the
step-batch topic: messages are std_msgs/msg/Float64MultiArray carrying
:data:`railvib_ros.protocol.step_record.STEP_FIELDS`, one record or a batch of them per message.
Records are returned run by run, each run in receive order (:func:`read_step_rows`); a run
is split into segments where Ks3 (field ``elastic_layer_stiffness_n_per_m``) changes, the
stream segment changes or the step index goes back (simulator restart); a ramped change
(consecutive short segments, the simulator's ramp stages) and the settling time of each
stream segment are transitions.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from railvib_ros.errors import InputFileError
from railvib_ros.protocol.graph import IRREGULARITY_TOPIC, root_name, STEP_TOPIC, TOPIC_TYPES
from railvib_ros.protocol.step_record import (
    BATCH_LABEL, decode_records, KNOWN_LABELS, LAYOUT_LABEL, STEP_FIELDS,
    StepRecords, upgraded_rows)

__all__ = ['MESSAGE_TYPE', 'output_step_s', 'read_step_records', 'read_step_rows', 'Segment',
           'segments', 'streamed_track_s']

MESSAGE_TYPE = TOPIC_TYPES[STEP_TOPIC]


def read_step_rows(bag_path: Path | str, *, topic: str = STEP_TOPIC) -> np.ndarray:
    """Raw (N, FIELD_COUNT) records of ``topic`` in the bag, run by run.

    The records of each simulator run (``run_id``) stay in the order they were received;
    the runs follow one another in the order they first appear (a restarted simulator, or a
    second one in the domain, never interleaves with the first).

    Raises:
        InputFileError: the bag cannot be opened, lacks the topic, has the wrong message
            type, or holds a message that is not a step record.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    path = Path(bag_path)
    if not path.exists():
        raise InputFileError(f'{path}: no such bag')
    typestore = get_typestore(Stores.ROS2_KILTED)
    try:
        with AnyReader([path], default_typestore=typestore) as reader:
            connections = [c for c in reader.connections if c.topic == topic]
            if not connections:
                topics = sorted({c.topic for c in reader.connections})
                raise InputFileError(f'{path}: no topic {topic} (topics: '
                                     f'{", ".join(topics) or "none"})')
            wrong = [c.msgtype for c in connections if c.msgtype != MESSAGE_TYPE]
            if wrong:
                raise InputFileError(f'{path}: {topic} has type {wrong[0]}, not {MESSAGE_TYPE}')
            rows = []
            for connection, _, raw in reader.messages(connections=connections):
                message: Any = reader.deserialize(raw, connection.msgtype)
                labels = [dim.label for dim in message.layout.dim]
                batch = labels[:1] == [BATCH_LABEL]  # n records in one message
                if batch:
                    labels = labels[1:]
                if labels and labels[0].startswith('step') and labels[0] not in KNOWN_LABELS:
                    raise InputFileError(f'{path}: {topic}: record layout {labels[0][:40]} is '
                                         f'not one this version reads ({LAYOUT_LABEL})')
                label = labels[0] if labels and labels[0] in KNOWN_LABELS else LAYOUT_LABEL
                fields = KNOWN_LABELS[label]
                data = np.asarray(message.data, dtype=float)
                if data.size != fields and not (batch and data.size % fields == 0):
                    raise InputFileError(f'{path}: {topic}: message of {data.size} values, a '
                                         f'step record has {fields}')
                rows.append(upgraded_rows(data.reshape(-1, fields), label))
    except InputFileError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises many types; report one line
        raise InputFileError(f'{path}: cannot read bag: {type(exc).__name__}: {exc} (a bag whose '
                             f'recorder was killed: railvib bag-repair {path}, or railvib '
                             'analyze --repair)') from None
    if not rows:
        raise InputFileError(f'{path}: {topic} holds no messages')
    table = np.vstack(rows)
    run_ids = table[:, STEP_FIELDS.index('run_id')]
    _, first_seen, rank = np.unique(run_ids, return_index=True, return_inverse=True)
    return table[np.argsort(np.argsort(first_seen)[rank], kind='stable')]


def read_step_records(bag_path: Path | str, *, topic: str = STEP_TOPIC) -> StepRecords:
    """Decoded step records of ``topic`` in receive order (see :func:`read_step_rows`)."""
    return decode_records(read_step_rows(bag_path, topic=topic))


@dataclass(frozen=True)
class Segment:
    """Steps [start, stop) of the records with constant Ks3 (N/m) and Cs3 (N·s/m).

    A ``transition`` is not analysed: a ramp between two settled values (Ks3 and Cs3 are
    then those of its first step) or the settling time at the start of a stream segment.
    """

    start: int
    stop: int
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    transition: bool = False


def segments(records: StepRecords, *, transition_steps: int = 0,
             settle_steps: int = 0) -> list[Segment]:
    """Split the records where Ks3 or Cs3 changes, the stream segment changes or the step
    index does not increase (a restarted simulator).

    The first ``settle_steps`` of every stream segment (the vehicle starts there at rest, the
    rear axle reaches the rail later) are a transition; so are consecutive pieces of at most
    ``transition_steps`` steps between two value changes (the stages of a ramped change).
    """
    count = records.time_s.size
    if count == 0:
        return []
    restart = ((np.diff(records.step_index) <= 0) | (np.diff(records.segment) != 0)
               | (np.diff(records.run_id) != 0))
    change = ((np.diff(records.stiffness_n_per_m) != 0)
              | (np.diff(records.damping_n_s_per_m) != 0) | restart)
    starts = np.concatenate([[0], np.flatnonzero(restart) + 1])
    settled = np.minimum(np.append(starts[1:], count), starts + settle_steps)
    bounds = np.unique(np.concatenate([[0, count], np.flatnonzero(change) + 1, settled]))
    settling = {int(a) for a, b in zip(starts, settled) if b > a}
    restarts = set(starts.tolist())
    found: list[Segment] = []
    for a, b in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
        if any(start <= a < stop for start, stop in zip(starts, settled)):
            found.append(Segment(a, b, float(records.stiffness_n_per_m[a]),
                                 float(records.damping_n_s_per_m[a]), transition=True))
            continue
        short = 0 < b - a <= transition_steps and 0 < a and b < count
        previous = found[-1] if found else None
        if (short and previous is not None and previous.transition and a not in restarts
                and previous.start not in settling):
            found[-1] = Segment(previous.start, b, previous.stiffness_n_per_m,
                                previous.damping_n_s_per_m, transition=True)
            continue
        found.append(Segment(start=a, stop=b,
                             stiffness_n_per_m=float(records.stiffness_n_per_m[a]),
                             damping_n_s_per_m=float(records.damping_n_s_per_m[a]),
                             transition=short))
    return found


def output_step_s(records: StepRecords) -> float:
    """The output step (s): median difference of consecutive sim times.

    Raises:
        InputFileError: fewer than 2 records or non-increasing times.
    """
    steps = np.diff(records.time_s)
    steps = steps[steps > 0]
    if steps.size == 0:
        raise InputFileError('need at least 2 step records with increasing sim_time_s')
    return float(np.median(steps))


def streamed_track_s(bag_path: Path | str, *, step_topic: str = STEP_TOPIC) -> float | None:
    """Seconds of track the generator streamed beside ``step_topic`` (its namespace's
    irregularity topic) as the bag holds them: distinct samples over the stream's rate; None
    when the bag does not hold that topic."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    namespace = step_topic[:len(step_topic) - len(root_name(step_topic) or STEP_TOPIC)]
    topic = namespace + IRREGULARITY_TOPIC
    seconds = 0.0
    with AnyReader([Path(bag_path)], default_typestore=get_typestore(Stores.ROS2_KILTED)) \
            as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        if not connections:
            return None
        seen: dict[tuple[str, int], float] = {}   # (stream, first index) -> seconds
        for connection, _, raw in reader.messages(connections=connections):
            message: Any = reader.deserialize(raw, connection.msgtype)
            label = message.layout.dim[0].label if message.layout.dim else ''
            fields = dict(part.split('=', 1) for part in label.split(';')[1:] if '=' in part)
            data = np.asarray(message.data, dtype=float)
            if 'rate_hz' not in fields or not data.size:
                continue
            seen[(fields.get('stream', ''), int(data[0]))] = (
                message.layout.dim[0].size / float(fields['rate_hz']))
        seconds = sum(seen.values())
    return seconds
