"""The P2 force of a dipped joint's kink against Jenkins et al.'s formula and its two-mass
system (railvib_ros.analysis.p2_check)."""
from __future__ import annotations

import dataclasses
import math

import pytest

from railvib_ros.analysis.p2_check import (
    jenkins_p2_increment_n, rigid_wheel_mass_kg, run_p2, two_mass_p2_increment_n)
from railvib_ros.cli import p2_check
from railvib_ros.model.presets import load_vehicle_config

VEHICLE = load_vehicle_config()
# a rigid wheel (Ks3 1e11 N/m: hub and wheelset as one) without the primary damper, which
# acts on the unsprung mass and adds ~1.5 % to P2: the system of the formula
RIGID_WHEEL = dataclasses.replace(
    VEHICLE.preset('physical', track_support='jenkins_1974'),
    primary_damping_n_s_per_m=0.0).with_elastic_layer(stiffness_n_per_m=1e11)
LAYER = RIGID_WHEEL.track_support.layers[0]


def test_the_formula_as_published():
    # Jenkins et al. (1974) with their track (245 kg, 150 MN/m, 55.4 kN·s/m) and 1000 kg
    # unsprung, 2α = 4 mrad at 20 m/s: 0.08·√(1000/1245)·(1 − π·55.4e3/(4√(1.5e8·1245)))
    # ·√(1.5e8·1000)
    expected = 0.08 * math.sqrt(1000 / 1245) * (
        1 - math.pi * 55.4e3 / (4 * math.sqrt(1.5e8 * 1245))) * math.sqrt(1.5e8 * 1000)
    computed = jenkins_p2_increment_n(1000.0, LAYER, 0.004, 20.0)
    assert computed == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(24.97e3, rel=1e-3)
    assert rigid_wheel_mass_kg(RIGID_WHEEL) == 1000.0   # 300 kg hub + 1400/2 kg wheelset


def test_the_two_mass_system_tends_to_the_formula_for_a_rigid_contact():
    # the formula's idealisation: contact rigid, damping to first order. The exact peak of a
    # damped oscillator started with a velocity, exp(−ζ/√(1−ζ²)·atan(√(1−ζ²)/ζ)), is 0.9077
    # for ζ = 0.0641, the formula's 1 − πζ/2 is 0.8993: the limit is 1.0093
    zeta = LAYER.damping_n_s_per_m / (2 * math.sqrt(LAYER.stiffness_n_per_m * 1245.0))
    exact = math.exp(-zeta / math.sqrt(1 - zeta ** 2) * math.atan(math.sqrt(1 - zeta ** 2)
                                                                  / zeta))
    limit = exact / (1 - math.pi * zeta / 2)
    assert limit == pytest.approx(1.0093, abs=1e-4)
    ratio = (two_mass_p2_increment_n(1000.0, 1e14, LAYER, 0.004, 20.0)
             / jenkins_p2_increment_n(1000.0, LAYER, 0.004, 20.0))
    assert ratio == pytest.approx(limit, rel=2e-3)


@pytest.mark.parametrize('speed_m_per_s', [10.0, 30.0])
@pytest.mark.parametrize('total_angle_rad', [0.002, 0.006])
def test_p2_of_a_rigid_wheel_is_that_of_the_two_mass_system(speed_m_per_s, total_angle_rad):
    response = run_p2(RIGID_WHEEL, VEHICLE.simulation, speed_m_per_s=speed_m_per_s,
                      total_angle_rad=total_angle_rad)
    assert response.p2_increment_n == pytest.approx(response.two_mass_increment_n, rel=0.01)
    # with the real contact spring (k_H 1.55e9 N/m) the formula, for a rigid contact, comes
    # out 6 % below the two-mass system, ~6.5 % below the model without primary damper
    ratio = response.p2_increment_n / response.jenkins_increment_n
    assert 1.05 < ratio < 1.09, ratio


@pytest.mark.parametrize('speed_m_per_s', [10.0, 30.0])
def test_p2_meets_the_formula_where_its_idealisation_holds(speed_m_per_s):
    # a contact 1e4 × stiffer (Young's modulus × 1e6): the formula to 2.5 %
    stiff = dataclasses.replace(RIGID_WHEEL, youngs_modulus_pa=1e6 * RIGID_WHEEL.youngs_modulus_pa)
    response = run_p2(stiff, VEHICLE.simulation, speed_m_per_s=speed_m_per_s,
                      total_angle_rad=0.004)
    assert response.p2_increment_n == pytest.approx(response.jenkins_increment_n, rel=0.025)


def test_the_p2_formula_needs_one_layer():
    with pytest.raises(ValueError, match='one layer'):
        run_p2(VEHICLE.preset('physical', track_support='zhai_2004'), VEHICLE.simulation,
               speed_m_per_s=20.0, total_angle_rad=0.004)


def test_command_writes_the_figure_and_the_table(tmp_path, capsys):
    code = p2_check.main(['--output-dir', str(tmp_path), '--speeds', '20', '--angles',
                          '0.004', '--ks3-values', '1e8,1e10'])
    assert code == 0, capsys.readouterr().err
    table = (tmp_path / 'p2.md').read_text()
    rows = [line for line in table.splitlines() if line.startswith('| ') and 'N' not in line]
    assert [row.split(' | ')[:2] for row in rows] == [
        ['| 20', '4'], ['| 1e+08', '20'], ['| 1e+10', '20']]
    assert (tmp_path / 'p2.png').stat().st_size > 10_000


@pytest.mark.parametrize('arguments, reason', [
    (['--track-support', 'zhai_2004'], 'one layer'),
    (['--track-support', 'slab'], 'unknown track support'),
    (['--rigid-ks3', '-1'], '--rigid-ks3 must be a finite number > 0')])
def test_bad_input_is_one_line(tmp_path, capsys, arguments, reason):
    assert p2_check.main(arguments + ['--output-dir', str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('railvib p2-check: error: ') and reason in err and err.count('\n') == 1
    assert not list(tmp_path.iterdir())
