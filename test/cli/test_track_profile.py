"""The offline track_profile command: CSV + PNG, clean one-line failures."""
from __future__ import annotations

import numpy as np

from railvib_ros.cli.track_profile import main


def test_writes_csv_and_png(tmp_path, capsys):
    csv, png = tmp_path / 'profile.csv', tmp_path / 'profile.png'
    status = main(['--preset', 'fra_class_6_metro', '--duration-s', '20', '--csv', str(csv),
                   '--png', str(png)])
    assert status == 0
    lines = csv.read_text(encoding='utf-8').splitlines()
    assert lines[0] == 'sample,position_m,time_s,left_rail_m,right_rail_m'
    table = np.loadtxt(csv, delimiter=',', skiprows=1)
    assert table.shape == (20_000, 5)                        # 20 s at 1 kHz
    np.testing.assert_allclose(np.diff(table[:, 1]), 22.22 / 1000.0, rtol=1e-6)
    assert table[0, 3] == 0.0 and table[0, 4] == 0.0          # fade-in from exactly zero
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'wrote' in capsys.readouterr().out


def test_paper_preset_warns_about_validity(tmp_path, capsys):
    status = main(['--preset', 'paper_condition_3', '--duration-s', '0.5',
                   '--csv', str(tmp_path / 'p.csv'), '--png', str(tmp_path / 'p.png')])
    assert status == 0
    assert 'railvib track-profile: warning: band' in capsys.readouterr().err


def test_unknown_preset_fails_cleanly(tmp_path, capsys):
    status = main(['--preset', 'nope', '--csv', str(tmp_path / 'x.csv'),
                   '--png', str(tmp_path / 'x.png')])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith('railvib track-profile: error: ') and err.count('\n') == 1
    assert 'Traceback' not in err and not (tmp_path / 'x.csv').exists()


def test_bad_config_file_and_bad_values_fail_cleanly(tmp_path, capsys):
    bad = tmp_path / 'track.yaml'
    bad.write_text('default_preset: a\npresets: [1, 2\n', encoding='utf-8')
    assert main(['--config', str(bad)]) == 2
    assert 'not valid YAML' in capsys.readouterr().err
    assert main(['--duration-s', '-1', '--csv', str(tmp_path / 'y.csv'),
                 '--png', str(tmp_path / 'y.png')]) == 2
    assert '--duration-s' in capsys.readouterr().err
    assert main(['--seed', '-3', '--csv', str(tmp_path / 'z.csv'),
                 '--png', str(tmp_path / 'z.png')]) == 2
    assert 'seed must be an integer >= 0' in capsys.readouterr().err
    assert main(['--csv', str(tmp_path / 'no' / 'dir.csv'),
                 '--png', str(tmp_path / 'w.png')]) == 2
    assert capsys.readouterr().err.startswith('railvib track-profile: error: ')
