"""The main job end to end: graph up, Ks3 changed half-way, bag recorded and summarised."""
from __future__ import annotations

import csv

import pytest

from railvib_ros.cli import demo
from railvib_ros.analysis.study import load_study
from railvib_ros.nodes.parameters import node_defaults

pytestmark = pytest.mark.graph  # the demo starts the graph's node processes


def test_demo_records_and_summarises_a_stiffness_change(tmp_path, capsys):
    # 4 s: the change lands after the first 1 Hz status past half-way, well before the end
    assert demo.main(['--duration-s', '4', '--ks3', '3.0e+8',
                      '--output-dir', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'set Ks3 = 3e+08 N/m' in out and 'accepted' in out
    assert "exit codes: {'bag_recorder': 0, 'vehicle_simulator': 0, 'track_irregularity': 0}" \
        in out
    (run,) = tmp_path.iterdir()
    assert (run / 'bag' / 'metadata.yaml').is_file()
    assert (run / 'analysis' / 'analysis_time_history.png').is_file()
    with (run / 'analysis' / 'analysis_metrics.csv').open() as stream:
        rows = list(csv.DictReader(stream))
    # two settled Ks3 segments (the preset's, then the new value) × 8 wheels, the 4000 steps
    # of 4000 samples (the stream's end flushed) but the settling time at
    # the start (study.yaml's analysis_start_s) and the ramp between them
    # (stiffness_ramp_s), which are not analysed
    assert sorted({float(row['ks3_n_per_m']) for row in rows}) == [1.0e8, 3.0e8]
    assert len(rows) == 16
    steps = sum(int(row['steps']) for row in rows if row['wheel'] == 'axle1_left')
    ramp_steps = round(node_defaults('vehicle_simulator')['stiffness_ramp_s'] / 1e-3)
    settle_steps = round(load_study().analysis_start_s / 1e-3)
    assert steps == pytest.approx(4000 - ramp_steps - settle_steps, abs=10)
    assert 'not analysed' in out


def test_demo_runs_a_train_and_analyses_each_car(tmp_path, capsys):
    assert demo.main(['--duration-s', '3', '--vehicles', '2', '--output-dir',
                      str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.count('N/m on /car') == 2 and out.count(': accepted') == 2
    (run,) = tmp_path.iterdir()
    for car in ('car1', 'car2'):
        with (run / 'analysis' / car / 'analysis_metrics.csv').open() as stream:
            rows = list(csv.DictReader(stream))
        assert len({row['wheel'] for row in rows}) == 8  # every wheel of this car
