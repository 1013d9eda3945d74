"""``sweep``: one sweep point equals a single model run; the command writes CSV/figures/report."""
from __future__ import annotations

import csv
import dataclasses
import warnings

import numpy as np
import pytest

from railvib_ros.analysis.comfort import comfort_metrics
from railvib_ros.analysis.metrics import wheel_metrics
from railvib_ros.analysis.study import build_tasks, load_study, run_sweep
from railvib_ros.cli.sweep import main
from railvib_ros.model.assembly import WHEEL_NAMES
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer


def test_default_study_is_table2_times_paper_conditions() -> None:
    study = load_study()
    vehicle = load_vehicle_config()
    tasks = build_tasks(study, vehicle, load_track_config())
    assert len(tasks) == 6 and study.duration_s == 10.0
    physical = [t for t in tasks if t.preset == 'physical'][0]
    assert physical.ks3_n_per_m == tuple(1000 * v for v in vehicle.table2_ks3_n_per_m)
    printed = [t for t in tasks if t.preset == 'paper_as_printed'][0]
    assert printed.ks3_n_per_m == vehicle.table2_ks3_n_per_m
    assert physical.settings.substeps == 10         # 10 kHz conditions at 1 ms output


def test_sweep_point_equals_a_single_model_run() -> None:
    study = dataclasses.replace(load_study(), vehicle_presets=('physical',),
                                ks3_n_per_m=(1.5e6, 3.0e6), track_conditions=(
                                    'paper_condition_2',), duration_s=1.5, analysis_start_s=1.0)
    vehicle, track = load_vehicle_config(), load_track_config()
    result = run_sweep(build_tasks(study, vehicle, track), study)
    params = vehicle.preset('physical')
    condition = track.preset('paper_condition_2')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        synth = RailProfileSynthesizer.from_preset(condition)
    settings = dataclasses.replace(vehicle.simulation, substeps=10)
    front = (np.arange(1500 * 10) + 1) * condition.step_m
    rail = np.empty((1500 * 10, 8))
    for axle, behind in enumerate(trailing_distances_m(params)):
        rail[:, 2 * axle], rail[:, 2 * axle + 1] = synth.evaluate(front - behind)
    rail = rail.reshape(1500, 10, 8)
    for ks3 in (1.5e6, 3.0e6):
        single = VehicleSimulator(params=params.with_elastic_layer(stiffness_n_per_m=ks3),
                                  settings=settings, input_samples_per_step=10).run(rail)
        window = slice(999, None)                         # t >= 1.0 s
        expected = wheel_metrics(single.hub_acceleration_m_per_s2[window],
                                 single.contact_force_n[window],
                                 static_load_n=result.tasks[0].static_load_n, step_s=1e-3,
                                 contact_lost=single.contact_lost[window])
        comfort = comfort_metrics(single.floor_acceleration_m_per_s2[window], step_s=1e-3)
        rows = [r for r in result.rows if r['ks3_n_per_m'] == ks3]
        assert [r['wheel'] for r in rows] == list(WHEEL_NAMES)
        for index, row in enumerate(rows):
            for name, value in expected.row(index).items():
                assert row[name] == pytest.approx(value, rel=1e-8, abs=1e-9), name
            assert row['sperling_wz_car_floor_rear'] == pytest.approx(
                comfort['sperling_wz'][2], rel=1e-8)


def test_sweep_command_writes_csv_figures_and_report(tmp_path, capsys) -> None:
    report = tmp_path / 'study' / 'report.md'
    code = main(['--presets', 'physical,paper_as_printed', '--conditions', 'paper_condition_3',
                 '--ks3', '1e6,2e6,3e6', '--duration-s', '1.2', '--jobs', '2',
                 '--output-dir', str(tmp_path / 'out'), '--report', str(report),
                 '--no-progress'])
    assert code == 0, capsys.readouterr().err
    with (tmp_path / 'out' / 'sweep_metrics.csv').open() as stream:
        table = list(csv.DictReader(stream))
    assert len(table) == 2 * 3 * len(WHEEL_NAMES)
    assert {row['preset'] for row in table} == {'physical', 'paper_as_printed'}
    # the report's tables are the CSV's axle1_left rows: range and ΔP/P0 per preset and Ks3
    tables = _report_tables(report.read_text())
    for row in (r for r in table if r['wheel'] == 'axle1_left'):
        ks3, preset = float(row['ks3_n_per_m']), row['preset']
        reported = tables[preset, 'paper_condition_3'][f'{ks3:.4g}']
        assert float(reported[0]) == pytest.approx(float(row['accel_range_m_per_s2']),
                                                   rel=1e-5)
        assert float(reported[5]) == pytest.approx(float(row['unloading_ratio']), rel=1e-3)
    pngs = sorted(p.name for p in report.parent.glob('*.png'))
    assert 'physical_range_vs_ks3.png' in pngs and len(pngs) == 12


def _report_tables(text: str) -> dict[tuple[str, str], dict[str, list[str]]]:
    """The report's per-condition tables: (preset, condition) → Ks3 text → the other cells."""
    tables: dict[tuple[str, str], dict[str, list[str]]] = {}
    preset = condition = ''
    for line in text.splitlines():
        if line.startswith('## Preset '):
            preset = line.split('`')[1]
        elif line.startswith('### '):
            condition = line[4:].strip()
        elif line.startswith('| ') and condition and line[2:3].isdigit():
            cells = [cell.strip() for cell in line.strip('|').split('|')]
            tables.setdefault((preset, condition), {})[cells[0]] = cells[1:]
    return tables


def test_sweep_errors_are_one_line(capsys) -> None:
    assert main(['--presets', 'nonexistent', '--no-progress']) == 2
    err = capsys.readouterr().err
    assert err.startswith('railvib sweep: error: ')
    assert 'nonexistent' in err and err.count('\n') == 1
