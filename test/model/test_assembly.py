"""Assembly of M, K, C, static equilibrium and modes, against hand calculations."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from railvib_ros.model.assembly import (
    assemble, DOF_COUNT, DOF_NAMES, dominant_dof, elements, ElementKind, modal_frequencies_hz,
    static_equilibrium, WHEEL_NAMES)


def test_dof_and_element_counts():
    # 3 car + 2×3 bogie + 4×2 wheelset + 8 hub = 25 DOF (the paper, section 2: "one body,
    # two bogies, four pairs of wheels, and eight elastic layers"; 3, 3, 2 and 1 DOF each)
    assert DOF_COUNT == 25 == len(set(DOF_NAMES))
    assert len(WHEEL_NAMES) == 8


def test_element_list(physical):
    kinds = [element.kind for element in elements(physical)]
    assert kinds.count(ElementKind.SECONDARY) == 4
    assert kinds.count(ElementKind.PRIMARY) == 8
    assert kinds.count(ElementKind.ELASTIC_LAYER) == 8


@pytest.mark.parametrize('preset', ['physical', 'paper_as_printed'])
def test_matrices_symmetric_and_definite(vehicle_config, preset):
    matrices = assemble(vehicle_config.preset(preset))
    for matrix in (matrices.mass, matrices.stiffness, matrices.damping,
                   matrices.suspension_stiffness):
        np.testing.assert_array_equal(matrix, matrix.T)
    assert np.all(np.linalg.eigvalsh(matrices.stiffness) > 0)  # contact springs ground it
    assert np.min(np.linalg.eigvalsh(matrices.damping)) > -1e-9 * np.max(matrices.damping)
    # without the contact springs the vehicle floats: 5 zero-energy modes, the whole vehicle's
    # bounce, pitch and roll, and each bogie pitching with its wheelsets about its pivot
    # (the secondary suspension sits at the pivot, so it does not resist bogie pitch)
    eigenvalues = np.linalg.eigvalsh(matrices.suspension_stiffness)
    assert np.sum(eigenvalues < 1e-9 * eigenvalues.max()) == 5


def test_hertz_constants(physical):
    contact = assemble(physical).contact
    # paper eq. 17a: (2/3)·2.06e11/(1-0.3)·(0.45·0.3)^0.25 = 1.189e11 N/m^1.5
    assert contact.coefficient_n_per_m1_5 == pytest.approx(1.189e11, rel=1e-3)
    # paper eq. 16: (52000/8 + 1600/4 + 1400/2 + 300)·9.8 = 77 420 N
    assert contact.static_load_n == pytest.approx(77420.0, rel=1e-12)
    # k_H = dP/dδ of the paper's eq. 17b at the static load: 1.5·C_H^(2/3)·P0^(1/3) ≈ 1.5e9 N/m
    assert contact.tangent_stiffness_n_per_m == pytest.approx(1.546e9, rel=1e-3)


def test_zhai_hertz_coefficient_and_its_effect_on_p1(physical):
    # Zhai, "Vehicle-Track Coupled Dynamics" (Springer 2020), ch. 2: δ = G·P^(2/3) with
    # G = 4.57·R^-0.149·1e-8 m/N^(2/3) for a conical tread; R = 0.45 m: G = 5.148e-8, so
    # C_H = G^-1.5 = 8.563e10 N/m^1.5 and k_H = 1.5·C_H^(2/3)·P0^(1/3) = 1.242e9 N/m
    zhai = assemble(dataclasses.replace(physical, hertz_coefficient='zhai')).contact
    assert zhai.coefficient_n_per_m1_5 == pytest.approx(8.563e10, rel=1e-3)
    assert zhai.tangent_stiffness_n_per_m == pytest.approx(1.242e9, rel=1e-3)
    # Jenkins et al. (1974): P1 - P0 = 2α·v·√(k_H·m_u), so 10 % lower than with the paper's k_H
    paper = assemble(physical).contact
    ratio = math.sqrt(zhai.tangent_stiffness_n_per_m / paper.tangent_stiffness_n_per_m)
    assert ratio == pytest.approx(0.896, abs=1e-3)


@pytest.mark.parametrize('preset', ['physical', 'paper_as_printed'])
def test_static_sag_matches_hand_calculation(vehicle_config, preset):
    p = vehicle_config.preset(preset)
    g = p.gravity_m_per_s2
    # load path of the symmetric vehicle, per element
    secondary = p.car_mass_kg * g / 4 / p.secondary_stiffness_n_per_m
    primary = (p.car_mass_kg / 8 + p.bogie_mass_kg / 4) * g / p.primary_stiffness_n_per_m
    layer = ((p.car_mass_kg / 8 + p.bogie_mass_kg / 4 + p.wheelset_mass_kg / 2) * g
             / p.elastic_layer_stiffness_n_per_m)
    p0 = (p.car_mass_kg / 8 + p.bogie_mass_kg / 4 + p.wheelset_mass_kg / 2 + p.hub_mass_kg) * g
    contact = (p0 / assemble(p).contact.coefficient_n_per_m1_5) ** (2 / 3)  # Hertz δ0
    static = static_equilibrium(p)
    assert static.sag_m('hub_axle3_right_bounce') == pytest.approx(contact, rel=1e-9)
    assert static.sag_m('wheelset2_bounce') == pytest.approx(contact + layer, rel=1e-9)
    assert static.sag_m('bogie1_bounce') == pytest.approx(contact + layer + primary, rel=1e-9)
    assert static.sag_m('car_bounce') == pytest.approx(
        contact + layer + primary + secondary, rel=1e-9)
    np.testing.assert_allclose(static.contact_load_n, p0, rtol=1e-9)
    roll_and_pitch = [i for i, name in enumerate(DOF_NAMES) if not name.endswith('bounce')]
    np.testing.assert_allclose(static.displacement_m[roll_and_pitch], 0.0, atol=1e-12)


def test_modal_frequencies_plausible(physical):
    matrices = assemble(physical)
    frequencies, shapes = modal_frequencies_hz(matrices)
    modes = {dominant_dof(shapes[:, i], matrices.mass): f for i, f in enumerate(frequencies)}
    # car bounce 0.4-1.5 Hz and bogie ~6-14 Hz for the kN/m reading: the ranges of passenger
    # vehicles (Iwnicki (ed.), Handbook of Railway Vehicle Dynamics, CRC Press, 2006)
    assert 0.4 < modes['car_bounce'] < 2.0
    assert 6.0 < modes['bogie1_bounce'] < 15.0
    # hub on contact spring: sqrt((k_H + Ks3)/Mtan)/2π ≈ 357-375 Hz
    hub = [f for i, f in enumerate(frequencies)
           if dominant_dof(shapes[:, i], matrices.mass).startswith('hub')]
    k = matrices.contact.tangent_stiffness_n_per_m + physical.elastic_layer_stiffness_n_per_m
    expected = np.sqrt(k / physical.hub_mass_kg) / (2 * np.pi)
    assert len(hub) == 8
    np.testing.assert_allclose(hub, expected, rtol=0.01)
