"""``analyze BAG``: per-segment metrics from a bag equal the metrics of the offline run."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from railvib_ros.analysis.bag import segments
from railvib_ros.analysis.comfort import comfort_metrics
from railvib_ros.analysis.metrics import wheel_metrics
from railvib_ros.analysis.bag_summary import segment_rows
from railvib_ros.cli.analyze import main
from railvib_ros.model.assembly import assemble, WHEEL_NAMES
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.protocol.step_record import (
    decode_records, encode_record, FIELD_COUNT, LAYOUT_LABEL, STEP_FIELDS)

TOPIC = '/railvib/vehicle/step'
# the first analysis_start_s (study.yaml, 1 s) of a stream segment is its settling time
SETTLE_STEP, CHANGE_STEP, STEPS = 1000, 1500, 1900


def _offline_run():
    """Physical preset, Ks3 2e6 -> 3e6 N/m at step 500; records and the raw outputs."""
    config = load_vehicle_config()
    params = config.preset('physical')
    simulator = VehicleSimulator(params=params.with_elastic_layer(stiffness_n_per_m=2e6),
                                 settings=config.simulation)
    rows, accel, force, lost, floor = [], [], [], [], []
    for step in range(STEPS + simulator.lookahead_steps):
        if simulator.step_index == CHANGE_STEP and len(rows) == CHANGE_STEP:
            simulator.set_elastic_layer(stiffness_n_per_m=3e6)
        t = (step + 1) * 1e-3
        rail = (1.5e-4 * (1 - np.cos(2 * np.pi * 20 * t))
                + 3e-6 * np.sin(2 * np.pi * 250 * t)) * np.array([1.0, 0.8] * 4)
        result = simulator.push(rail)
        if result is None:  # the first steps wait for the reconstruction's look-ahead
            continue
        rows.append(encode_record(
            result, step_index=simulator.step_index,
            stiffness_n_per_m=simulator.params.elastic_layer_stiffness_n_per_m,
            damping_n_s_per_m=simulator.params.elastic_layer_damping_n_s_per_m,
            starved=False, out=np.empty(FIELD_COUNT)))
        accel.append(result.hub_acceleration_m_per_s2.copy())
        force.append(result.contact_force_n.copy())
        lost.append(result.contact_lost.copy())
        floor.append(result.floor_acceleration_m_per_s2.copy())
    return (np.vstack(rows), np.array(accel), np.array(force), np.array(lost),
            np.array(floor), assemble(params).contact.static_load_n)


def _write_mcap(path: Path, rows: np.ndarray) -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    msg_type = store.types['std_msgs/msg/Float64MultiArray']
    layout = store.types['std_msgs/msg/MultiArrayLayout'](
        dim=[store.types['std_msgs/msg/MultiArrayDimension'](
            label=LAYOUT_LABEL, size=FIELD_COUNT, stride=FIELD_COUNT)], data_offset=0)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection(TOPIC, msg_type.__msgtype__, typestore=store)
        for row in rows:
            writer.write(connection, int(round(row[0] * 1e9)), store.serialize_cdr(
                msg_type(layout=layout, data=np.ascontiguousarray(row)), msg_type.__msgtype__))
    return path


def test_analyze_matches_offline_metrics(tmp_path, capsys) -> None:
    rows, accel, force, lost, floor, p0 = _offline_run()
    bag = _write_mcap(tmp_path / 'bag', rows)
    out = tmp_path / 'out'
    assert main([str(bag), '--output-dir', str(out), '--preset', 'physical']) == 0
    out_text = capsys.readouterr().out
    assert '3 segment(s)' in out_text and 'not analysed (settling, ramps): 0.001-1.000 s' \
        in out_text
    assert (out / 'analysis_time_history.png').stat().st_size > 10_000
    with (out / 'analysis_metrics.csv').open() as stream:
        table = list(csv.DictReader(stream))
    assert len(table) == 2 * len(WHEEL_NAMES)
    for number, part in enumerate((slice(SETTLE_STEP, CHANGE_STEP), slice(CHANGE_STEP, STEPS)),
                                  start=1):
        expected = wheel_metrics(accel[part], force[part], static_load_n=p0, step_s=1e-3,
                                 contact_lost=lost[part])
        comfort = comfort_metrics(floor[part], step_s=1e-3)
        got = [row for row in table if int(row['segment']) == number]
        assert float(got[0]['ks3_n_per_m']) == (2e6, 3e6)[number - 1]
        assert int(got[0]['steps']) == part.stop - part.start
        for index, row in enumerate(got):
            assert row['wheel'] == WHEEL_NAMES[index]
            for name, value in expected.row(index).items():
                assert float(row[name]) == pytest.approx(value, rel=1e-9, abs=1e-12), name
            assert float(row['sperling_wz_car_floor_centre']) == pytest.approx(
                comfort['sperling_wz'][1], rel=1e-9)
            assert float(row['iso2631_awk_m_per_s2_car_floor_front']) == pytest.approx(
                comfort['iso2631_awk_m_per_s2'][0], rel=1e-9)
    # The Ks3 change matters to the numbers (the test can tell the segments apart).
    assert got[0]['accel_rms_m_per_s2'] != table[0]['accel_rms_m_per_s2']


def test_analyze_marks_the_segments_with_under_sampled_steps(tmp_path, capsys) -> None:
    clean = _offline_run()[0]
    rows = clean.copy()
    rows[CHANGE_STEP + 100:CHANGE_STEP + 350, STEP_FIELDS.index('under_sampled')] = 1.0
    out, out_clean = tmp_path / 'out', tmp_path / 'out_clean'
    assert main([str(_write_mcap(tmp_path / 'clean', clean)), '--output-dir', str(out_clean),
                 '--preset', 'physical']) == 0
    capsys.readouterr()
    assert main([str(_write_mcap(tmp_path / 'bag', rows)), '--output-dir', str(out),
                 '--preset', 'physical']) == 0
    text = capsys.readouterr().out
    # the figure shades the flagged steps: the same run's figure without them differs
    figure = 'analysis_time_history.png'
    assert (out / figure).read_bytes() != (out_clean / figure).read_bytes()
    assert '250 under-sampled step(s)' in text
    marked = [line.split()[0] for line in text.splitlines() if 'axle1_left' in line]
    assert marked == ['1', '2*'], text
    assert '* under-sampled steps in the segment' in text and 'sub-step rate' in text
    with (out / 'analysis_metrics.csv').open() as stream:
        counts = {row['segment']: int(row['under_sampled_steps'])
                  for row in csv.DictReader(stream)}
    assert counts == {'1': 0, '2': 250}


def test_analyze_errors_are_one_line(tmp_path, capsys) -> None:
    assert main([str(tmp_path / 'missing')]) == 2
    assert capsys.readouterr().err.strip().startswith('railvib analyze: error: ')
    rows = _offline_run()[0][:20]
    bag = _write_mcap(tmp_path / 'bag', rows)
    assert main([str(bag), '--topic', '/nothing', '--output-dir', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'no topic /nothing' in err


@pytest.mark.parametrize('length', [2, 3, 7, 15, 199])
def test_short_segments_get_metrics_without_a_fluctuation_coefficient(length) -> None:
    # a Ks3 segment shorter than two fluctuation windows, of any length (odd ones included)
    rows = _offline_run()[0][:300].copy()
    rows[100:100 + length, 2] = 5e6
    records = decode_records(rows)
    found = segments(records)
    table = segment_rows(records, found, static_load_n=77420.0)
    short = [row for row in table if row['ks3_n_per_m'] == 5e6]
    assert len(short) == len(WHEEL_NAMES) and all(row['steps'] == length for row in short)
    assert all(np.isnan(row['fluctuation_coefficient']) for row in short)
    assert all(np.isfinite(row['accel_rms_m_per_s2']) for row in short)


def test_a_torn_bag_is_refused_with_its_remedy(tmp_path, capsys) -> None:
    # what a killed recorder leaves: an MCAP file without its summary and footer
    bag = _write_mcap(tmp_path / 'bag', _offline_run()[0][:20])
    (mcap,) = bag.glob('*.mcap')
    mcap.write_bytes(mcap.read_bytes()[:-200])
    assert main([str(bag), '--output-dir', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'cannot read bag' in err
    assert f'railvib bag-repair {bag}' in err and 'railvib analyze --repair' in err
