"""The dipped-joint check against the closed forms of the continuous problem."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from railvib_ros.analysis.defect_check import run_defect_check
from railvib_ros.cli import defect_check
from railvib_ros.cli.common import command_defaults
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.track.defects import DippedJoint
from railvib_ros.track.presets import load_track_config

VEHICLE = load_vehicle_config()
TRACK = load_track_config()
PAPER_PRESETS = [TRACK.preset(name) for name in command_defaults(
    defect_check.COMMAND, {}, names=('track_presets',))['track_presets']]


@pytest.mark.parametrize('speed_m_per_s', [10.0, 22.22])
@pytest.mark.parametrize('total_angle_rad', [0.002, 0.005])
@pytest.mark.parametrize('ks3_n_per_m', [1.0e7, 1.0e8])
def test_p1_of_an_isolated_joint_is_the_closed_form(speed_m_per_s, total_angle_rad,
                                                    ks3_n_per_m):
    # linear contact (the defaults): the force rise at the joint is the ramp response of the
    # hub on the contact spring (Rao, Mechanical Vibrations, sec. 4.5) to 1.5 %, and Jenkins
    # et al.'s (1974) rigid-track P1 − P0 = 2α·v·√(k_H·m_hub) to 3 %
    params = VEHICLE.preset('physical').with_elastic_layer(stiffness_n_per_m=ks3_n_per_m,
                                                           damping_n_s_per_m=None)
    preset = dataclasses.replace(PAPER_PRESETS[0], speed_m_per_s=speed_m_per_s, defects=(
        DippedJoint(position_m=20.0, total_angle_rad=total_angle_rad, length_m=1.0),))
    (response,) = run_defect_check(params, VEHICLE.simulation, [preset])
    assert response.isolated_p1_increment_n == pytest.approx(response.sdof_increment_n,
                                                             rel=0.015)
    assert response.isolated_p1_increment_n == pytest.approx(response.jenkins_increment_n,
                                                             rel=0.03)
    assert response.jenkins_increment_n == pytest.approx(
        # k_H of the paper eq. 17a at P0 (model_info), m_hub of its Table 1
        total_angle_rad * speed_m_per_s * np.sqrt(1.546e9 * 300.0), rel=1e-3)


@pytest.mark.parametrize('scheme', [None, 'hertz'])
def test_force_fluctuation_grows_with_the_defect_as_the_paper_finds(scheme):
    # the paper's verification (its Figure 5): three V-shaped defects, fluctuation growing
    settings = VEHICLE.settings(scheme=scheme)
    responses = run_defect_check(VEHICLE.preset('physical'), settings, PAPER_PRESETS)
    fluctuation = [r.fluctuation for r in responses]
    rise = [r.p1_increment_n for r in responses]
    assert fluctuation[0] < fluctuation[1] < fluctuation[2]
    assert rise[0] < rise[1] < rise[2] and rise[0] > 0.3 * responses[0].static_load_n


def test_command_writes_the_figure_and_the_table(tmp_path, capsys):
    code = defect_check.main(['--output-dir', str(tmp_path), '--track-presets',
                              'paper_v_defect_1,paper_v_defect_3'])
    assert code == 0, capsys.readouterr().err
    table = (tmp_path / 'v_defects_default.md').read_text()
    assert table.count('| paper_v_defect_') == 2
    assert (tmp_path / 'v_defects_default.png').stat().st_size > 10_000


@pytest.mark.parametrize('arguments, reason', [
    (['--track-presets', 'fra_class_5_metro'], 'needs exactly one dipped joint'),
    (['--track-presets', 'nowhere'], 'nowhere'),
    (['--track-support', 'zhai_2004'], 'for a track support use p2_check')])
def test_bad_input_is_one_line(tmp_path, capsys, arguments, reason):
    assert defect_check.main(arguments + ['--output-dir', str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('railvib defect-check: error: ')
    assert reason in err and err.count('\n') == 1
    assert not list(tmp_path.iterdir())
