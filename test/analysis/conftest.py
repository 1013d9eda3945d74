"""Fixtures for the analysis tests: an offline run with a Ks3 change, written to a bag."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.protocol.step_record import encode_record, FIELD_COUNT, LAYOUT_LABEL

TOPIC = '/railvib/vehicle/step'
KS3_STEPS = ((2.0e6, 400), (3.0e6, 350))   # (Ks3 N/m, steps): one change at step 400


@pytest.fixture(scope='session')
def offline_rows() -> np.ndarray:
    """(750, FIELD_COUNT) step records of the physical preset over a 30 Hz + 300 Hz rail."""
    config = load_vehicle_config()
    params = config.preset('physical')
    simulator = VehicleSimulator(params=params.with_elastic_layer(
        stiffness_n_per_m=KS3_STEPS[0][0]), settings=config.simulation)
    rows: list[np.ndarray] = []
    ends = np.cumsum([count for _, count in KS3_STEPS])
    step = 0
    while len(rows) < ends[-1]:
        # the Ks3 of the step this push completes (the look-ahead delays it a few pushes)
        ks3 = KS3_STEPS[int(np.searchsorted(ends, len(rows), side='right'))][0]
        if simulator.params.elastic_layer_stiffness_n_per_m != ks3:
            simulator.set_elastic_layer(stiffness_n_per_m=ks3)
        t = (step + 1) * 1e-3
        rail = 1e-4 * (1 - np.cos(2 * np.pi * 30 * t)) + 2e-6 * np.sin(2 * np.pi * 300 * t)
        rail = np.full(8, rail) * np.array([1.0, 0.7] * 4)
        result = simulator.push(rail)
        step += 1
        if result is None:  # the first steps wait for the reconstruction's look-ahead
            continue
        rows.append(encode_record(
            result, step_index=simulator.step_index, stiffness_n_per_m=ks3,
            damping_n_s_per_m=simulator.params.elastic_layer_damping_n_s_per_m,
            starved=False, out=np.empty(FIELD_COUNT)))
    return np.vstack(rows)


def write_bag(path: Path, rows: np.ndarray, *, storage: str = 'mcap',
              topic: str = TOPIC, label: str = LAYOUT_LABEL) -> Path:
    """Write ``rows`` as std_msgs/Float64MultiArray CDR messages to a rosbag2 v9 bag, each
    labelled ``label`` (a record layout's id)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    typestore = get_typestore(Stores.ROS2_KILTED)
    message_type = typestore.types['std_msgs/msg/Float64MultiArray']
    layout_type = typestore.types['std_msgs/msg/MultiArrayLayout']
    dimension_type = typestore.types['std_msgs/msg/MultiArrayDimension']
    fields = rows.shape[1]
    layout = layout_type(dim=[dimension_type(label=label, size=fields, stride=fields)],
                         data_offset=0)
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        connection = writer.add_connection(topic, message_type.__msgtype__, typestore=typestore)
        for row in rows:
            message = message_type(layout=layout, data=np.ascontiguousarray(row))
            writer.write(connection, int(round(row[0] * 1e9)),
                         typestore.serialize_cdr(message, message_type.__msgtype__))
    return path


@pytest.fixture(scope='session')
def bag_writer():
    """The :func:`write_bag` helper."""
    return write_bag
