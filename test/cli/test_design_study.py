"""The design_study command: a small grid end to end, and bad input."""
from __future__ import annotations

import pytest

from railvib_ros.cli.design_study import main


def test_a_small_study_writes_the_table_the_figures_and_the_report(tmp_path, capsys):
    config = tmp_path / 'design.yaml'
    config.write_text('''vehicle_preset: physical
ks3_n_per_m: {log_start: 1.0e+6, log_stop: 1.0e+10, count: 3}
cs3_n_s_per_m: [2.0e+3, 2.0e+4]
speeds_m_per_s: [22.22]
excitations: [fra_class_6_metro, fra_class_6_joint]
track_supports: [rigid, zhai_2004]
seed_count: 2
duration_s: 6.0
output_step_s: 0.001
analysis_start_s: 1.0
confidence: 0.9
equal_within_fraction: 0.05
max_layer_compression_m: 1.5e-3
contact_model: linear
''')
    out = tmp_path / 'out'
    code = main(['--config', str(config), '--output-dir', str(out), '--no-progress',
                 '--jobs', '1'])
    assert code == 0, capsys.readouterr().err
    lines = (out / 'design_table.csv').read_text().splitlines()
    assert len(lines) == 1 + 3 * 2 * 2 * 2 * 2
    report = (out / 'report.md').read_text()
    for section in ('fra_class_6_metro on rigid', 'fra_class_6_joint on zhai_2004'):
        assert f'## {section}' in report
    assert 'distinguishable' in report
    # the answer first: within the buildable Ks3 (1e8 of 1e6, 1e8, 1e10: 0.75 mm), vs rigid
    assert report.index('## Recommendations') < report.index('## What was run')
    assert 'so Ks3 ≥ 1e+08 N/m' in report
    row = next(line for line in report.splitlines()
               if line.startswith('| fra_class_6_joint on rigid | '))
    assert any(answer in row for answer in ('Ks3 1e+08 N/m', 'any Ks3 1e+08-1e+10 N/m',
                                            'the rigid wheel')), row
    figures = sorted(p.name for p in out.glob('*.png'))
    assert figures == [f'{e}_on_{s}_vs_ks3.png' for e in ('fra_class_6_joint', 'fra_class_6_metro')
                       for s in ('rigid', 'zhai_2004')] + [
        'map_dynamic_load_factor.png', 'map_hub_accel_rms_m_per_s2.png',
        'pareto_hub_rms_vs_floor_awk.png']
    for name in figures:
        assert f']({name})' in report


@pytest.mark.parametrize('arguments, reason', [
    (['--seeds', '0'], 'seed_count: must be in [1, 1000]'),
    (['--excitations', 'cobbles'], "unknown preset 'cobbles'"),
    (['--track-supports', 'slab'], "unknown track support 'slab'"),
    (['--duration-s', '-1'], 'duration_s: must be > 0'),
    (['--jobs', '0'], '--jobs must be >= 1'),
    (['--config', '/nonexistent.yaml'], 'nonexistent.yaml'),
    (['--scheduler', 'tcp://127.0.0.1:9', '--engine', 'processes'], 'needs --engine dask'),
    (['--excitations', 'paper_v_defect_1'], 'the defect at 19.5-20.5 m lies outside the track'),
    (['--scheduler', 'tcp://127.0.0.1:9', '--seeds', '1', '--excitations',
      'fra_class_6_metro'], 'cannot reach the Dask scheduler at tcp://127.0.0.1:9'),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, arguments, reason):
    if 'cannot reach' in reason:
        pytest.importorskip('dask.distributed', reason='dask.distributed not installed')
    out = tmp_path / 'out'
    assert main(arguments + ['--output-dir', str(out), '--no-progress']) == 2
    err = capsys.readouterr().err
    assert err.startswith('railvib design-study: error: ')
    assert reason in err and err.count('\n') == 1
    assert not out.exists()
